# These run the `rgmt` binary as a user does.
rgmt_test(motion_cli_test SOURCES motion_cli_test.cc LIBS rgmt::cli rgmt::motion)
add_dependencies(motion_cli_test rgmt)
rgmt_test(stats_cli_test SOURCES stats_cli_test.cc LIBS rgmt::cli rgmt::launch)
target_compile_definitions(stats_cli_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(stats_cli_test rgmt)
rgmt_test(deploy_cli_test SOURCES deploy_cli_test.cc ${CMAKE_SOURCE_DIR}/tests/common/bus/bus_test_util.cc
          LIBS rgmt::cli rgmt::nn SERIAL)
target_compile_definitions(deploy_cli_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(deploy_cli_test rgmt)
