rgmt_test(reward_test SOURCES reward_test.cc LIBS rgmt::env rgmt::config)
rgmt_test(env_test SOURCES env_test.cc LIBS rgmt::env rgmt::config)
rgmt_test(observation_test SOURCES observation_test.cc LIBS rgmt::env rgmt::config)
rgmt_test(randomization_test SOURCES randomization_test.cc LIBS rgmt::env rgmt::config)
