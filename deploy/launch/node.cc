#include "deploy/launch/node.h"

#include "deploy/launch/supervisor.h"

namespace rgmt::deploy {

StatusOr<NodePlace> PlaceNode(const NodeLayout& l) {
  if (l.node < 0 || (l.num_nodes > 0 && l.node >= l.num_nodes)) {
    return InvalidArgumentError("node " + std::to_string(l.node) + " is not one of the job's " +
                                std::to_string(l.num_nodes) + " nodes");
  }
  if (l.learner_nodes < 1 || (l.num_nodes > 0 && l.learner_nodes > l.num_nodes)) {
    return InvalidArgumentError("learner nodes (" + std::to_string(l.learner_nodes) +
                                ") must be 1 .. the job's nodes (" + std::to_string(l.num_nodes) +
                                ")");
  }
  if (l.head_actors < 0 || l.actors_per_node < 0) {
    return InvalidArgumentError("head actors (" + std::to_string(l.head_actors) +
                                ") and actors per node (" + std::to_string(l.actors_per_node) +
                                ") must be >= 0");
  }
  NodePlace p;
  if (l.node == 0) {
    p.kind = NodeKind::kHead;
    p.num_actors = l.head_actors;
  } else if (l.node < l.learner_nodes) {
    p.kind = NodeKind::kLearnerRank;
  } else {
    p.kind = NodeKind::kActors;
    p.first_actor = l.head_actors + (l.node - l.learner_nodes) * l.actors_per_node;
    p.num_actors = l.actors_per_node;
  }
  if (p.first_actor + p.num_actors > l.num_actors) {
    return InvalidArgumentError(
        "node " + std::to_string(l.node) + "'s actors " + std::to_string(p.first_actor) + " .. " +
        std::to_string(p.first_actor + p.num_actors - 1) + " are beyond the run's " +
        std::to_string(l.num_actors) + " (runtime.num_actors)");
  }
  return p;
}

StatusOr<std::vector<std::string>> DiscoveryServerCommand(const std::string& server,
                                                          const std::string& listen) {
  const size_t colon = server.rfind(':');
  const std::string port = colon == std::string::npos ? "" : server.substr(colon + 1);
  if (port.empty() || port.find_first_not_of("0123456789") != std::string::npos) {
    return InvalidArgumentError("runtime.bus.discovery_server ('" + server +
                                "') must be host:port");
  }
  std::vector<std::string> cmd;
  if (const std::string bin = FindInPath("fast-discovery-server"); !bin.empty()) {
    cmd = {bin};
  } else if (const std::string fastdds = FindInPath("fastdds"); !fastdds.empty()) {
    cmd = {fastdds, "discovery"};
  } else {
    return FailedPreconditionError(
        "a discovery server is configured but neither fast-discovery-server nor fastdds is "
        "on PATH (Fast DDS's tools; deploy/install-deps.sh installs them)");
  }
  cmd.insert(cmd.end(), {"-i", "0", "-l", listen, "-p", port});
  return cmd;
}

std::vector<std::string> SrunLearnerWrapper(const std::string& srun, int nodes,
                                            const std::string& nodelist, const std::string& mpi) {
  const std::string n = std::to_string(nodes);
  return {srun,
          "--overlap",
          "--nodes=" + n,
          "--ntasks=" + n,
          "--ntasks-per-node=1",
          "--nodelist=" + nodelist,
          "--mpi=" + mpi,
          "--kill-on-bad-exit=1"};
}

}  // namespace rgmt::deploy
