find_package(Catch2 2 REQUIRED)
include(Catch)
# Catch2's own discovery script cuts a case name at ';' into two ctest cases that run
# nothing; this copy keeps the name whole. `--warn NoTests` fails a case whose name
# matches no test instead of passing it.
set(_CATCH_DISCOVER_TESTS_SCRIPT ${PROJECT_SOURCE_DIR}/cmake/CatchAddTests.cmake)

# nlh_test_support: the identification solvers on the default model, instantiated once
# (tests/support/identify_fixture.cpp) for every test that includes identify_fixture.hpp.
add_library(nlh_test_support STATIC support/identify_fixture.cpp)
target_include_directories(nlh_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nlh_test_support PUBLIC nlharvest::nlharvest Catch2::Catch2)
target_compile_options(nlh_test_support PRIVATE ${NLH_WARNINGS})

# Test programs whose cases all run in seconds but whose compile is long (test_laws: 320 s at
# -O3 for 5 s of cases) compile at -O1 in Release builds: shorter builds, still quick runs.
# The programs that run long (identification, friction memory, residual surface, the apps)
# stay at the build type's level.
set(NLH_QUICK_TESTS test_laws test_hb_friction test_harmonic_balance test_rig test_numerical_failure
  test_filtered_records test_integrator test_core test_virtual_rig test_paper)

# Every tests/test_*.cpp is one test program; its TEST_CASEs are registered with ctest.
file(GLOB NLH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${NLH_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE nlh_app_support Catch2::Catch2WithMain)
  # Only the programs that use the compiled fixture link (and so wait for) the library.
  file(STRINGS ${source} uses_support REGEX "#include \"support/identify_fixture.hpp\"")
  if(uses_support)
    target_link_libraries(${name} PRIVATE nlh_test_support)
  endif()
  target_compile_options(${name} PRIVATE ${NLH_WARNINGS})
  if(name IN_LIST NLH_QUICK_TESTS)
    target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1>)  # after, so it wins over -O3
  endif()
  target_compile_definitions(${name} PRIVATE NLH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             NLH_BINARY_DIR="${PROJECT_BINARY_DIR}")
  catch_discover_tests(${name} EXTRA_ARGS --warn NoTests
                       PROPERTIES ENVIRONMENT "NLH_BIN=${PROJECT_BINARY_DIR}/apps")
endforeach()

# The Slurm job-array script (scripts/cluster-sweep.sh), every task run locally and merged.
add_test(NAME cluster_sweep_array
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_sweep_test.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR}/apps ${CMAKE_CURRENT_BINARY_DIR}/cluster_sweep)

# ctest -j starts the costliest cases first when it knows their cost; its own cost file
# cannot hold names with spaces (CMake < 4), so the measured costs (tests/test_costs.txt,
# written by scripts/test-costs.sh) are set as COST properties after the cases are
# discovered. Included last, after every catch_discover_tests include.
set(NLH_TEST_COSTS ${CMAKE_CURRENT_SOURCE_DIR}/test_costs.txt)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/set_test_costs.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/set_test_costs.cmake @ONLY)
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/set_test_costs.cmake)
