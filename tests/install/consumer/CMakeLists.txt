# A program outside the project, built against an installed skinbank (tests/install/install_test.sh).
cmake_minimum_required(VERSION 3.25)
project(skinbank_consumer LANGUAGES CXX C)
find_package(skinbank 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE skinbank::skinbank)
