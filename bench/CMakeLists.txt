# Every bench/bench_*.cpp is one benchmark program (run by bench/run, never by ctest).
file(GLOB NLH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${NLH_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE nlh_app_support)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)   # tests/support/: shared references
  target_compile_options(${name} PRIVATE ${NLH_WARNINGS})
  nlh_use_pch(${name} nlh_pch_apps)
endforeach()
