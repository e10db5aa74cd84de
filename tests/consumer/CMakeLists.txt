# A user's project: links the installed nlharvest through its package config.
cmake_minimum_required(VERSION 3.16)
project(nlharvest_consumer LANGUAGES CXX)
find_package(nlharvest 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE nlharvest::nlharvest)
target_compile_options(consumer PRIVATE -Wall -Wextra -Wpedantic -Werror)
