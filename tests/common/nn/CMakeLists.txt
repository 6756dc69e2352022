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
