cmake_minimum_required(VERSION 3.16)
project(nlharvest VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NLH_BUILD_TESTS "Build the test suite" ON)
option(NLH_BUILD_APPS "Build the command-line apps" ON)
option(NLH_BUILD_BENCH "Build the benchmarks" ON)
option(NLH_BUILD_EXAMPLES "Build the examples (run by ctest when NLH_BUILD_TESTS is on)" ON)
# scripts/sanitize.sh turns this on for its clang build: the apps and benchmarks then share
# one PCH in which clang instantiates the library's templates once (CMake's
# PCH_INSTANTIATE_TEMPLATES) instead of once per program. Off by default: GCC cannot keep
# those instantiations in a PCH (a TU measured slower with one), and without it every
# program checks its own includes.
option(NLH_PCH "Compile the apps and benchmarks with a shared precompiled header" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED CONFIG COMPONENTS cvode)

# ---- the header-only library ----
add_library(nlharvest INTERFACE)
add_library(nlharvest::nlharvest ALIAS nlharvest)
target_include_directories(nlharvest INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(nlharvest INTERFACE Eigen3::Eigen SUNDIALS::cvode)
target_compile_features(nlharvest INTERFACE cxx_std_17)

set(NLH_WARNINGS -Wall -Wextra -Wpedantic)
include(cmake/NlhPch.cmake)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(DIRECTORY include/nlharvest DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS nlharvest EXPORT nlharvestTargets)
install(EXPORT nlharvestTargets NAMESPACE nlharvest::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nlharvest)
configure_package_config_file(cmake/nlharvestConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/nlharvestConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nlharvest)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nlharvestConfigVersion.cmake
  COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nlharvestConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/nlharvestConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nlharvest)

# ---- app support (src/) and apps ----
if(NLH_BUILD_APPS OR NLH_BUILD_TESTS OR NLH_BUILD_BENCH)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Boost 1.66 REQUIRED COMPONENTS iostreams system filesystem)
  find_package(Threads REQUIRED)
  add_library(nlh_app_support INTERFACE)
  target_include_directories(nlh_app_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(nlh_app_support INTERFACE nlharvest::nlharvest CLI11::CLI11
    nlohmann_json::nlohmann_json Boost::iostreams Boost::system Boost::filesystem Threads::Threads)
  # With NLH_PCH the apps and the benchmarks share one precompiled header.
  nlh_pch_host(nlh_pch_apps <nlharvest/nlharvest.hpp> <nlh_app/cli.hpp> <nlh_app/sweep.hpp>
    <nlh_app/identify_app.hpp> <nlh_app/paper_section2.hpp> <nlh_app/random_app.hpp>
    <nlh_app/rig_outputs.hpp> <nlh_app/virtual_rig_app.hpp>)
  if(NLH_PCH)
    target_link_libraries(nlh_pch_apps PRIVATE nlh_app_support)
    target_compile_options(nlh_pch_apps PRIVATE ${NLH_WARNINGS})
  endif()
endif()

if(NLH_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(NLH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NLH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(NLH_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# ---- API reference (Doxygen, optional): cmake --build BUILD --target doc ----
find_package(Doxygen QUIET)
if(DOXYGEN_FOUND)
  set(NLH_DOC_DIR ${CMAKE_CURRENT_BINARY_DIR}/doc)
  configure_file(cmake/Doxyfile.in ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile @ONLY)
  add_custom_target(doc COMMAND ${CMAKE_COMMAND} -E make_directory ${NLH_DOC_DIR}
                    COMMAND ${DOXYGEN_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile
                    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                    COMMENT "API reference -> ${NLH_DOC_DIR}/html/index.html (warnings are errors)")
endif()
