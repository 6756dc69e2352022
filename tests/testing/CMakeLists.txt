add_library(rgmt_testing ../testing/testing.cc)
add_library(rgmt::testing ALIAS rgmt_testing)
target_compile_definitions(rgmt_testing PRIVATE
  RGMT_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  RGMT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
