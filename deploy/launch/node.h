// One cluster node's share of a run, as deploy/cluster/rgmt.sbatch lays a job out over its
// nodes: node 0 is the head (the discovery server, the coordinator, the learner or its rank
// 0, and head_actors actors with ids 0 ..); nodes 1 .. learner_nodes - 1 hold the other
// learner ranks (started by the head's srun step); every later node runs actors_per_node
// actors with the next ids. `rgmt node` (node_command.cc) runs that share under the same
// supervision as `rgmt train` (deploy/launch/launcher.h).
#ifndef RGMT_DEPLOY_LAUNCH_NODE_H_
#define RGMT_DEPLOY_LAUNCH_NODE_H_

#include <string>
#include <vector>

#include "common/util/status.h"
#include "deploy/launch/launcher.h"

namespace rgmt::deploy {

struct NodeLayout {
  int node = 0;             // this node (SLURM_NODEID)
  int num_nodes = 1;        // the job's (SLURM_JOB_NUM_NODES); 0: not checked
  int num_actors = 0;       // the run's actors (runtime.num_actors)
  int head_actors = 0;      // actors on node 0
  int actors_per_node = 0;  // actors on each node after the learner's
  int learner_nodes = 1;    // nodes 0 .. learner_nodes - 1 run learner ranks
};

enum class NodeKind { kHead, kLearnerRank, kActors };

struct NodePlace {
  NodeKind kind = NodeKind::kHead;
  int first_actor = 0;
  int num_actors = 0;
};

// Where `layout.node` stands; kInvalidArgument when the layout does not add up (a node
// beyond the job, actors beyond the run's).
StatusOr<NodePlace> PlaceNode(const NodeLayout& layout);

// The Fast DDS Discovery Server command for `host:port` (runtime.bus.discovery_server), listening
// on `listen`: the server binary itself (fast-discovery-server; `fastdds discovery` is a
// wrapper that would outlive a kill) when it is on PATH.
StatusOr<std::vector<std::string>> DiscoveryServerCommand(const std::string& server,
                                                          const std::string& listen);

// srun's command for a learner of `nodes` MPI ranks, one per node of `nodelist`, as a step
// of the job that overlaps the head's (--mpi=`mpi`).
std::vector<std::string> SrunLearnerWrapper(const std::string& srun, int nodes,
                                            const std::string& nodelist, const std::string& mpi);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_LAUNCH_NODE_H_
