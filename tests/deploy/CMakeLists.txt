rgmt_test(motion_cli_test SOURCES motion_cli_test.cc LIBS rgmt::deploy rgmt::motion)
add_dependencies(motion_cli_test rgmt)
rgmt_test(trainer_test SOURCES trainer_test.cc LIBS rgmt::deploy)
rgmt_test(supervisor_test SOURCES supervisor_test.cc LIBS rgmt::deploy)
target_compile_definitions(trainer_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Minutes of real training: deterministic (one sync actor), so load changes its time only.
# Deterministic (one sync actor), so load changes only its length: about 5 min on an idle
# 2-core box, more than 10 with a 2-actor training beside it (it timed out at 600 s so).
rgmt_test(g1_learns_test SOURCES g1_learns_test.cc LIBS rgmt::deploy rgmt::eval LABELS learning TIMEOUT 1800)
target_compile_definitions(g1_learns_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
rgmt_test(stats_cli_test SOURCES stats_cli_test.cc LIBS rgmt::deploy)
target_compile_definitions(stats_cli_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(stats_cli_test rgmt)
# Real processes over Fast DDS shared memory; serial: they sweep /dev/shm and load the CPUs.
rgmt_test(runtime_test SOURCES runtime_test.cc ${CMAKE_SOURCE_DIR}/tests/common/bus/bus_test_util.cc
          LIBS rgmt::deploy rgmt::bus SERIAL)
target_compile_definitions(runtime_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(runtime_test rgmt rgmt-actor rgmt-coordinator rgmt-learner)
math(EXPR cluster_timeout "300 * ${RGMT_TEST_TIMEOUT_SCALE}")
math(EXPR slurm_timeout "600 * ${RGMT_TEST_TIMEOUT_SCALE}")
# The Slurm node script on loopback (UDP + discovery server on 127.0.0.1).
add_test(NAME ClusterScript.LoopbackTwoNodes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_loopback_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(ClusterScript.LoopbackTwoNodes PROPERTIES RUN_SERIAL TRUE TIMEOUT ${cluster_timeout})
# The same with DDS-Security: every process and the discovery server secured.
add_test(NAME ClusterScript.LoopbackTwoNodesSecured
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_loopback_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin --secure)
set_tests_properties(ClusterScript.LoopbackTwoNodesSecured PROPERTIES RUN_SERIAL TRUE TIMEOUT ${cluster_timeout})
# Kills on a cluster node (rgmt node): restarts that recover, and an end that names the cause.
add_test(NAME ClusterScript.NodeFaultsRecoverOrEndNamingTheProcess
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_faults_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(ClusterScript.NodeFaultsRecoverOrEndNamingTheProcess PROPERTIES RUN_SERIAL TRUE TIMEOUT ${cluster_timeout})
# A learner killed and resumed: the checkpoints of an uninterrupted run, byte for byte.
add_test(NAME ResumeIdentity.AKilledAndResumedRunGivesTheUninterruptedCheckpoints
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/resume_identity_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(ResumeIdentity.AKilledAndResumedRunGivesTheUninterruptedCheckpoints PROPERTIES RUN_SERIAL TRUE TIMEOUT ${cluster_timeout})
# Two users' runs on one host at once (root creates the second user): both complete; on one
# explicit domain the second is refused at start instead of hanging.
add_test(NAME TwoUsers.RunsOfTwoUsersOnOneHostBothCompleteOrAreRefused
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/two_users_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(TwoUsers.RunsOfTwoUsersOnOneHostBothCompleteOrAreRefused PROPERTIES RUN_SERIAL TRUE TIMEOUT ${cluster_timeout})
# A disk that fills during a run (a small tmpfs; root): exit 3 and a readable run.db.
add_test(NAME FullDisk.ARunWhoseDiskFillsEndsWithExit3AndAReadableDatabase
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/full_disk_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(FullDisk.ARunWhoseDiskFillsEndsWithExit3AndAReadableDatabase PROPERTIES RUN_SERIAL TRUE TIMEOUT ${cluster_timeout})
# A real Slurm 22.05 cluster on this machine (munged, slurmctld, three slurmd; root):
# rgmt.sbatch on one node and on two, and kills inside a job (label slurm, about 90 s).
add_test(NAME Slurm.SbatchOneAndTwoNodes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(Slurm.SbatchOneAndTwoNodes PROPERTIES RUN_SERIAL TRUE TIMEOUT ${slurm_timeout} LABELS slurm)
rgmt_test(node_test SOURCES node_test.cc LIBS rgmt::deploy)
rgmt_test(reference_stream_test SOURCES reference_stream_test.cc LIBS rgmt::deploy)
rgmt_test(policy_runner_test SOURCES policy_runner_test.cc LIBS rgmt::deploy)
target_compile_definitions(policy_runner_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
rgmt_test(deploy_cli_test SOURCES deploy_cli_test.cc ${CMAKE_SOURCE_DIR}/tests/common/bus/bus_test_util.cc
          LIBS rgmt::deploy rgmt::nn SERIAL)
target_compile_definitions(deploy_cli_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(deploy_cli_test rgmt)
rgmt_test(svg_test SOURCES svg_test.cc LIBS rgmt::deploy)
rgmt_test(render_test SOURCES render_test.cc LIBS rgmt::deploy LABELS render)
target_compile_definitions(render_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(render_test rgmt)
rgmt_test(report_test SOURCES report_test.cc LIBS rgmt::deploy)
target_compile_definitions(report_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(report_test rgmt)
