include(GoogleTest)

# Test binaries live in build/tests, apart from the user-facing build/bin.
set(RGMT_TEST_BIN_DIR ${CMAKE_BINARY_DIR}/tests)

# A sanitized build runs every test 2-5x slower (nn_no_malloc_test: 710 s under ASan on the
# loaded 2-core machine): its ctest timeouts are scaled.
if(RGMT_SANITIZE)
  set(RGMT_TEST_TIMEOUT_SCALE 4)
else()
  set(RGMT_TEST_TIMEOUT_SCALE 1)
endif()

# rgmt_test(NAME SOURCES a.cc b.cc LIBS rgmt::x [LABELS l] [SERIAL] [TIMEOUT s (600)])
# SERIAL: never run beside another test (tests that sweep machine-wide state such as
# /dev/shm).
function(rgmt_test name)
  cmake_parse_arguments(T "SERIAL" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(RGMT_DEV_SKIP_MISSING)
    foreach(src ${T_SOURCES})
      get_filename_component(src_path ${src} ABSOLUTE BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
      if(NOT EXISTS ${src_path})
        message(WARNING "rgmt_test(${name}): ${src} missing, skipped (RGMT_DEV_SKIP_MISSING)")
        return()
      endif()
    endforeach()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} rgmt::testing GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${RGMT_TEST_BIN_DIR})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  math(EXPR T_TIMEOUT "${T_TIMEOUT} * ${RGMT_TEST_TIMEOUT_SCALE}")
  set(props TIMEOUT ${T_TIMEOUT})
  if(T_SERIAL)
    list(APPEND props RUN_SERIAL TRUE)
  endif()
  if(T_LABELS)
    list(APPEND props LABELS "${T_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES ${props})
endfunction()

# rgmt_bench(NAME SOURCES a.cc LIBS ...): built, not run by ctest.
function(rgmt_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE ${B_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

# The tree's C++ follows .clang-format (Google, 100 columns).
add_test(NAME Format.ClangFormat COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/format_check.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(Format.ClangFormat PROPERTIES TIMEOUT 300 LABELS format)
# The layout's include rules (README "Layout").
add_test(NAME Layering.IncludesFollowTheLayout COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layering_check.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(Layering.IncludesFollowTheLayout PROPERTIES TIMEOUT 120 LABELS format)

add_subdirectory(testing)
add_subdirectory(common)
add_subdirectory(deploy)
add_subdirectory(bench)
add_subdirectory(learner)
add_subdirectory(coordinator)
add_subdirectory(actor)
add_subdirectory(fuzz)
