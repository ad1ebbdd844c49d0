# OpenVDB installs its find module, FindOpenVDB.cmake, as <prefix>/lib[/<multiarch>]/cmake/OpenVDB
# rather than a package config: the folder is searched for in the prefixes CMake searches and put on
# CMAKE_MODULE_PATH. Used by the build and by the installed package (skinbankConfig.cmake).
find_path(SKINBANK_OPENVDB_MODULE_DIR FindOpenVDB.cmake
          PATHS ${CMAKE_PREFIX_PATH} ${CMAKE_SYSTEM_PREFIX_PATH}
          PATH_SUFFIXES lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB lib/cmake/OpenVDB lib64/cmake/OpenVDB
          NO_DEFAULT_PATH)
if(SKINBANK_OPENVDB_MODULE_DIR)
  list(APPEND CMAKE_MODULE_PATH ${SKINBANK_OPENVDB_MODULE_DIR})
endif()
