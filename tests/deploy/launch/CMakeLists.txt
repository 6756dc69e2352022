rgmt_test(trainer_test SOURCES trainer_test.cc LIBS rgmt::launch rgmt::analysis)
target_compile_definitions(trainer_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
rgmt_test(supervisor_test SOURCES supervisor_test.cc LIBS rgmt::launch)
rgmt_test(node_test SOURCES node_test.cc LIBS rgmt::launch)
# Minutes of real training. Deterministic (one sync actor), so load changes only its length:
# about 5 min on an idle 2-core box, more than 10 with a 2-actor training beside it (it timed
# out at 600 s so).
rgmt_test(g1_learns_test SOURCES g1_learns_test.cc LIBS rgmt::launch rgmt::eval LABELS learning TIMEOUT 1800)
target_compile_definitions(g1_learns_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Real processes over Fast DDS shared memory; serial: they sweep /dev/shm and load the CPUs.
rgmt_test(runtime_test SOURCES runtime_test.cc ${CMAKE_SOURCE_DIR}/tests/common/bus/bus_test_util.cc
          LIBS rgmt::launch rgmt::bus SERIAL)
target_compile_definitions(runtime_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(runtime_test rgmt rgmt-actor rgmt-coordinator rgmt-learner)
