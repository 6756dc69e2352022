rgmt_bench(mj_step_bench SOURCES mj_step_bench.cc LIBS rgmt::sim)
rgmt_bench(env_bench SOURCES env_bench.cc LIBS rgmt::env rgmt::config rgmt::motion)
rgmt_bench(motion_import_bench SOURCES motion_import_bench.cc LIBS rgmt::motion rgmt::testing)
rgmt_bench(nn_bench SOURCES nn_bench.cc LIBS rgmt::nn rgmt::util)
