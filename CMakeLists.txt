cmake_minimum_required(VERSION 3.25)
project(skinbank VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SKINBANK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SKINBANK_BUILD_TESTS "Build tests/ (needs GoogleTest)" ON)
option(SKINBANK_BUILD_BENCHMARKS "Build benchmarks/ (Google Benchmark, when found, for the microbenchmarks)" ON)
option(SKINBANK_BUILD_PYTHON "Build the Python module (needs pybind11 and the Python 3 headers)" ON)
option(SKINBANK_BUILD_MPI "Build skinbank-mpi (builds and augments across MPI ranks) when MPI is found" ON)
# A separate configuration (CC=clang CXX=clang++, e.g. build-fuzz/, made by scripts/fuzz): builds only
# the libFuzzer harnesses of tests/fuzz and the stream/store libraries they exercise, instrumented
# with ASan, UBSan and libFuzzer's coverage.
option(SKINBANK_FUZZ "Build only the libFuzzer harnesses in tests/fuzz (needs clang)" OFF)
# The libraries are static by default; shared, a program that links them carries none of their code
# and none of their private dependencies (dlib, OpenVDB, OpenEXR stay behind their own libraries).
option(BUILD_SHARED_LIBS "Build the skinbank libraries as shared libraries" OFF)
# Installed files are stripped of their debug information unless this is on (cmake/install.cmake).
option(SKINBANK_INSTALL_DEBUG_INFO "Keep the debug information in installed executables and libraries" OFF)

include(GNUInstallDirs)
if(BUILD_SHARED_LIBS)
  # Installed, the executables and libraries find the libraries relative to themselves, so that the
  # installation can be moved.
  file(RELATIVE_PATH skinbank_bin_to_lib ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR})
  set(CMAKE_INSTALL_RPATH "$ORIGIN" "$ORIGIN/${skinbank_bin_to_lib}")
endif()

# What stream/ and store/ need (all the fuzz configuration builds).
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(PNG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(TBB REQUIRED)  # store/ compresses chunks in parallel
find_package(nlohmann_json REQUIRED)  # store/ reads the subjects' parameters (JSON)

# The Python module links the static libraries into a shared object: they are compiled position
# independent, without semantic interposition (calls within a library stay direct, as in an executable).
if(SKINBANK_BUILD_PYTHON AND NOT SKINBANK_FUZZ)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# Warnings and sanitizers are applied per target through this interface library, not directory-wide.
add_library(skinbank_warnings INTERFACE)
target_compile_options(skinbank_warnings INTERFACE -Wall -Wextra -Wshadow)
if(CMAKE_POSITION_INDEPENDENT_CODE)
  target_compile_options(skinbank_warnings INTERFACE -fno-semantic-interposition)
endif()
if(SKINBANK_SANITIZE OR SKINBANK_FUZZ)
  # -fno-sanitize-recover: a UBSan finding aborts (fails the test or the fuzzer), it is not only printed.
  target_compile_options(skinbank_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(skinbank_warnings INTERFACE -fsanitize=address,undefined)
endif()

if(SKINBANK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SKINBANK_FUZZ needs clang (CC=clang CXX=clang++): libFuzzer is part of clang")
  endif()
  target_compile_options(skinbank_warnings INTERFACE -fsanitize=fuzzer-no-link)
  add_subdirectory(core)
  add_subdirectory(stream)
  add_subdirectory(store)
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(embree 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(meshoptimizer REQUIRED)
# OpenEXR's own package config (not OpenVDB's FindOpenEXR module), before OpenVDB, so that Imath::Imath
# comes from Imath's config with its include folder.
find_package(OpenEXR 3 CONFIG REQUIRED)  # float displacement maps (skinbank export, .exr)
pkg_check_modules(LIB3MF REQUIRED IMPORTED_TARGET lib3MF)  # print -o x.3mf
# OpenVDB ships a find module (FindOpenVDB.cmake) in its library folder, not a package config. The
# module sets BUILD_SHARED_LIBS ON (for Boost's sake) in the caller's scope: it is put back.
include(cmake/openvdb_module_path.cmake)
set(skinbank_shared ${BUILD_SHARED_LIBS})
find_package(OpenVDB REQUIRED)
set(BUILD_SHARED_LIBS ${skinbank_shared})

# Test data (real meshes) live outside the repository: ../shared/data beside the checkout, or
# $SKINBANK_DATA at test time.
set(SKINBANK_DEFAULT_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Default shared data folder")

add_subdirectory(core)
add_subdirectory(stream)
add_subdirectory(store)
add_subdirectory(compute)
add_subdirectory(compute/render)
add_subdirectory(compute/print)
add_subdirectory(compute/landmarks)
add_subdirectory(pipeline)
add_subdirectory(cli)
# skinbank-mpi: the only target that includes <mpi.h> and links MPI (skinbank itself never loads it).
if(SKINBANK_BUILD_MPI)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    add_subdirectory(cli/mpi)
  else()
    message(STATUS "MPI not found: skinbank-mpi is not built (Debian: libopenmpi-dev openmpi-bin)")
  endif()
endif()
if(SKINBANK_BUILD_PYTHON)
  add_subdirectory(python)
endif()
include(cmake/install.cmake)

if(SKINBANK_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SKINBANK_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
