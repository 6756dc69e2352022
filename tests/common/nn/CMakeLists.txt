# Gradient checks run in double on small configs; the paper's size only for shapes, batched
# equality and the allocation checks.
rgmt_test(nn_test
  SOURCES
    adam_test.cc
    attention_test.cc
    layers_test.cc
    losses_test.cc
    policy_config_test.cc
    policy_test.cc
    weights_io_test.cc
  LIBS rgmt::nn rgmt::util)
target_compile_definitions(nn_test PRIVATE RGMT_DOCS_DIR="${CMAKE_SOURCE_DIR}/docs")
find_program(RGMT_PYTHON3 python3)
if(RGMT_PYTHON3)
  target_compile_definitions(nn_test PRIVATE
    RGMT_PYTHON3="${RGMT_PYTHON3}" RGMT_NN_DOCS_DIR="${CMAKE_SOURCE_DIR}/docs")
endif()

rgmt_test(nn_no_malloc_test SOURCES no_malloc_test.cc LIBS rgmt_nn_nomalloc rgmt::util)

rgmt_test(nn_gemm_test SOURCES gemm_test.cc LIBS rgmt::nn rgmt::util)
# The same tests on an AVX2-only node: oneDNN capped at AVX2 must dispatch there and agree.
add_test(NAME GemmTest.OnAnAvx2OnlyNode COMMAND nn_gemm_test)
set_tests_properties(GemmTest.OnAnAvx2OnlyNode PROPERTIES ENVIRONMENT ONEDNN_MAX_CPU_ISA=AVX2 TIMEOUT 300)
