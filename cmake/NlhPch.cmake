# nlh_pch_host(HOST HEADERS...): with NLH_PCH, an object library HOST of one empty source
# that precompiles HEADERS; give it the usage requirements of the programs that will use
# it (a PCH is only valid with the flags and definitions it was built with).
# nlh_use_pch(TARGET HOST): with NLH_PCH, TARGET compiles with HOST's precompiled header.
function(nlh_pch_host host)
  if(NLH_PCH)
    file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/${host}.cpp CONTENT "")
    add_library(${host} OBJECT ${CMAKE_CURRENT_BINARY_DIR}/${host}.cpp)
    target_precompile_headers(${host} PRIVATE ${ARGN})
  endif()
endfunction()
function(nlh_use_pch target host)
  if(NLH_PCH)
    target_precompile_headers(${target} REUSE_FROM ${host})
  endif()
endfunction()
