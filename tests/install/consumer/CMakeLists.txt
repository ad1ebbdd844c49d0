# Programs outside the project, built against an installed skinbank (tests/install/install_test.sh).
# C++ only: the package must not need a C compiler.
cmake_minimum_required(VERSION 3.25)
project(skinbank_consumer LANGUAGES CXX)
# Package components asked for besides the core (landmarks, print, export).
set(SKINBANK_COMPONENTS "" CACHE STRING "find_package(skinbank) components")
find_package(skinbank 0.1 CONFIG REQUIRED COMPONENTS ${SKINBANK_COMPONENTS})

# The example of docs/library.md.
add_executable(reconstitute_example reconstitute_example.cpp)
target_link_libraries(reconstitute_example PRIVATE skinbank::skinbank)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE skinbank::skinbank)
