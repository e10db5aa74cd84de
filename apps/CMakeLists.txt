# Every apps/nlh-*.cpp is one thin command-line program of the same name.
file(GLOB NLH_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nlh-*.cpp)
foreach(source ${NLH_APP_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE nlh_app_support)
  target_compile_options(${name} PRIVATE ${NLH_WARNINGS})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()
