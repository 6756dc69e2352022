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
