rgmt_test(motion_cli_test SOURCES motion_cli_test.cc LIBS rgmt::deploy rgmt::motion)
add_dependencies(motion_cli_test rgmt)
