# Running training: the in-process trainer (actor, learner and coordinator over the in-memory
# bus), `rgmt train`'s process launcher, the Supervisor, and a cluster node's share.
add_library(rgmt_launch trainer.cc launcher.cc supervisor.cc node.cc)
add_library(rgmt::launch ALIAS rgmt_launch)
target_link_libraries(rgmt_launch PUBLIC rgmt::actor rgmt::bus rgmt::config rgmt::coordinator
                      rgmt::learner rgmt::protocol rgmt::store rgmt::util)
