rgmt_bench(mj_step_bench SOURCES mj_step_bench.cc LIBS rgmt::sim)
rgmt_bench(env_bench SOURCES env_bench.cc LIBS rgmt::env rgmt::config rgmt::motion)
rgmt_bench(motion_import_bench SOURCES motion_import_bench.cc LIBS rgmt::motion rgmt::testing)
rgmt_bench(bus_bench SOURCES bus_bench.cc ../common/bus/bus_test_util.cc LIBS rgmt::bus fastrtps fastcdr)
rgmt_bench(nn_bench SOURCES nn_bench.cc LIBS rgmt::nn rgmt::util)
rgmt_bench(learner_bench SOURCES learner_bench.cc LIBS rgmt::learner rgmt::config rgmt::env)
rgmt_bench(precision_bench SOURCES precision_bench.cc LIBS rgmt::actor rgmt::env rgmt::nn rgmt::config rgmt::motion)
rgmt_bench(runtime_bench SOURCES runtime_bench.cc ../common/bus/bus_test_util.cc
           LIBS rgmt::actor rgmt::bus rgmt::config rgmt::learner rgmt::protocol rgmt::store rgmt::testing)
target_compile_definitions(runtime_bench PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           RGMT_BENCH_DIR="${CMAKE_BINARY_DIR}/bench")
add_dependencies(runtime_bench rgmt rgmt-actor rgmt-coordinator rgmt-learner learner_bench)
rgmt_bench(survival_bench SOURCES survival_bench.cc LIBS rgmt::env rgmt::config rgmt::motion)
