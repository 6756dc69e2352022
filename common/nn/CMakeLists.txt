# common/nn: the policy network (Sec. "Policy Architecture"), its losses, Adam and the
# weights file. Float32 Eigen, forward and backward written here, gradient-checked in tests.
set(RGMT_NN_SOURCES
  activation.cc
  adam.cc
  attention.cc
  critic.cc
  fsq.cc
  gaussian.cc
  gemm.cc
  gemm_onednn.cc
  input_norm.cc
  layer_norm.cc
  linear.cc
  losses.cc
  mlp.cc
  network_io.cc
  params.cc
  parallel.cc
  policy.cc
  policy_config.cc
  slot_parallel.cc
  positional_embedding.cc
  transformer.cc
  weights_io.cc
)

function(rgmt_nn_library name)
  add_library(${name} ${ARGN} ${RGMT_NN_SOURCES})
  target_link_libraries(${name} PUBLIC Eigen3::Eigen rgmt::proto rgmt::util DNNL::dnnl)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(${name} PUBLIC OpenMP::OpenMP_CXX)
  endif()
  # GCC 12 takes Eigen's AVX-512 intrinsics (_mm512_undefined_ps) for uninitialized reads.
  if(RGMT_NATIVE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${name} PRIVATE -Wno-maybe-uninitialized)
  endif()
endfunction()

rgmt_nn_library(rgmt_nn)
add_library(rgmt::nn ALIAS rgmt_nn)

# The same sources with Eigen's runtime allocation check compiled in and assertions on (the
# check is an eigen_assert): only the no-malloc test links it (never mix it with rgmt_nn).
rgmt_nn_library(rgmt_nn_nomalloc EXCLUDE_FROM_ALL)
target_compile_definitions(rgmt_nn_nomalloc PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(rgmt_nn_nomalloc PUBLIC -UNDEBUG)
