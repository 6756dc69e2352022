include(GoogleTest)

# Test binaries live in build/tests, apart from the user-facing build/bin.
set(RGMT_TEST_BIN_DIR ${CMAKE_BINARY_DIR}/tests)

# rgmt_test(NAME SOURCES a.cc b.cc LIBS rgmt::x [LABELS l])
function(rgmt_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} rgmt::testing GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${RGMT_TEST_BIN_DIR})
  gtest_discover_tests(${name}
    DISCOVERY_TIMEOUT 120
    PROPERTIES LABELS "${T_LABELS}" TIMEOUT 600)
endfunction()

# rgmt_bench(NAME SOURCES a.cc LIBS ...): built, not run by ctest.
function(rgmt_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE ${B_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

add_subdirectory(testing)
add_subdirectory(common)
add_subdirectory(deploy)
add_subdirectory(bench)
