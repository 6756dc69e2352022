#include "deploy/launch/node.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace rgmt::deploy {
namespace {

// rgmt.sbatch's layout of 9 nodes, 2 learner ranks, 1 actor on the head and 4 per node.
NodeLayout Nine(int node) {
  NodeLayout l;
  l.node = node;
  l.num_nodes = 9;
  l.learner_nodes = 2;
  l.head_actors = 1;
  l.actors_per_node = 4;
  l.num_actors = 1 + 7 * 4;
  return l;
}

TEST(NodeTest, EveryActorIdIsPlacedOnceAcrossTheNodes) {
  std::vector<int> seen(29, 0);
  for (int node = 0; node < 9; ++node) {
    const StatusOr<NodePlace> p = PlaceNode(Nine(node));
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    EXPECT_EQ(p->kind, node == 0   ? NodeKind::kHead
                       : node == 1 ? NodeKind::kLearnerRank
                                   : NodeKind::kActors)
        << node;
    for (int a = p->first_actor; a < p->first_actor + p->num_actors; ++a) ++seen[a];
  }
  for (int a = 0; a < 29; ++a) EXPECT_EQ(seen[a], 1) << "actor " << a;
  const StatusOr<NodePlace> last = PlaceNode(Nine(8));
  EXPECT_EQ(last->first_actor, 25);
  EXPECT_EQ(last->num_actors, 4);
}

TEST(NodeTest, ALayoutThatDoesNotAddUpIsRefusedNamingWhy) {
  NodeLayout beyond = Nine(9);
  StatusOr<NodePlace> p = PlaceNode(beyond);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("node 9 is not one of the job's 9 nodes"), std::string::npos)
      << p.status().message();
  NodeLayout few = Nine(8);
  few.num_actors = 27;  // the last node's actors 25 .. 28
  p = PlaceNode(few);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("actors 25 .. 28 are beyond the run's 27"), std::string::npos)
      << p.status().message();
  NodeLayout ranks = Nine(0);
  ranks.learner_nodes = 10;
  EXPECT_FALSE(PlaceNode(ranks).ok());
  NodeLayout negative = Nine(0);
  negative.head_actors = -1;
  EXPECT_FALSE(PlaceNode(negative).ok());
}

TEST(NodeTest, TheDiscoveryServerListensOnTheConfiguredPort) {
  const StatusOr<std::vector<std::string>> cmd =
      DiscoveryServerCommand("10.0.0.1:11811", "127.0.0.1");
  ASSERT_TRUE(cmd.ok()) << cmd.status().ToString();  // deploy/install-deps.sh installs Fast DDS
  const std::vector<std::string> tail(cmd->end() - 6, cmd->end());
  EXPECT_EQ(tail, (std::vector<std::string>{"-i", "0", "-l", "127.0.0.1", "-p", "11811"}));
  for (const char* bad : {"10.0.0.1", "10.0.0.1:", "host:port", "h:118x"}) {
    const StatusOr<std::vector<std::string>> b = DiscoveryServerCommand(bad, "0.0.0.0");
    ASSERT_FALSE(b.ok()) << bad;
    EXPECT_NE(b.status().message().find("must be host:port"), std::string::npos) << bad;
  }
}

TEST(NodeTest, AMultiNodeLearnerIsOneOverlappingSrunStep) {
  const std::vector<std::string> w = SrunLearnerWrapper("/usr/bin/srun", 2, "n1,n2", "pmix");
  EXPECT_EQ(w, (std::vector<std::string>{"/usr/bin/srun", "--overlap", "--nodes=2", "--ntasks=2",
                                         "--ntasks-per-node=1", "--nodelist=n1,n2", "--mpi=pmix",
                                         "--kill-on-bad-exit=1"}));
}

}  // namespace
}  // namespace rgmt::deploy
