# The helper process of the multi-process bus tests.
add_executable(bus_test_peer bus_test_peer.cc bus_test_util.cc)
target_link_libraries(bus_test_peer PRIVATE rgmt::bus)
set_target_properties(bus_test_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${RGMT_TEST_BIN_DIR})

rgmt_test(in_memory_bus_test SOURCES in_memory_bus_test.cc bus_test_util.cc LIBS rgmt::bus)
rgmt_test(fastdds_workarounds_test SOURCES fastdds_workarounds_test.cc LIBS rgmt::bus)
rgmt_test(dds_bus_test SOURCES dds_bus_test.cc bus_test_util.cc LIBS rgmt::bus SERIAL)
rgmt_test(dds_multiprocess_test SOURCES dds_multiprocess_test.cc bus_test_util.cc LIBS rgmt::bus SERIAL)
target_compile_definitions(dds_multiprocess_test PRIVATE
  RGMT_BUS_PEER="$<TARGET_FILE:bus_test_peer>")
add_dependencies(dds_multiprocess_test bus_test_peer)
rgmt_test(make_bus_test SOURCES make_bus_test.cc bus_test_util.cc LIBS rgmt::bus SERIAL)
rgmt_test(security_test SOURCES security_test.cc bus_test_util.cc LIBS rgmt::bus SERIAL)
