// The learner's MPI ranks (learner/learner_ranks.h): an update gives the same bits in one
// process and over 2 or 3 ranks (Open MPI, shared memory on this machine), for any thread
// count; and the slot layout the bits depend on (nn/parallel.h) covers a batch in balanced
// ranges.
#include "learner/learner_ranks.h"

#include <gtest/gtest.h>

#include <numeric>
#include <string>
#include <vector>

#include "common/nn/parallel.h"
#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::learner {
namespace {

const std::string kProbe = std::string(RGMT_TEST_BIN_DIR) + "/learner_ranks_probe";

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// The probe's output file (checkpoint bytes + per-update statistics), run by `ranks`
// processes (0: without mpirun) with `threads` threads each.
std::string RunProbe(const rgmt::testing::TempDir& dir, int ranks, int threads, int chunk) {
  const std::string out =
      dir.File("probe_" + std::to_string(ranks) + "_" + std::to_string(threads) + ".out");
  std::string cmd;
  if (ranks > 0) {
    for (const std::string& a : LocalMpirunCommand(ranks)) cmd += Quote(a) + " ";
  }
  cmd += Quote(kProbe) + " " + Quote(out) + " " + std::to_string(threads) + " " +
         std::to_string(chunk);
  const auto [rc, text] = rgmt::testing::RunCommand(cmd);
  EXPECT_EQ(rc, 0) << cmd << "\n" << text;
  StatusOr<std::string> bytes = ReadFile(out);
  EXPECT_TRUE(bytes.ok()) << cmd << "\n" << text;
  return bytes.ok() ? *bytes : "";
}

TEST(SlotLayoutTest, SlotsFollowTheBatchAndCoverItInBalancedRanges) {
  nn::ParallelOptions o;
  o.chunk_size = 128;
  o.slots = 64;
  EXPECT_EQ(nn::ForBatch(o, 100).slots, 1);
  EXPECT_EQ(nn::ForBatch(o, 300).slots, 3);
  EXPECT_EQ(nn::ForBatch(o, 24576).slots, 64) << "the paper's mini-batch fills 64 slots";
  for (const nn::Index total :
       {nn::Index{1}, nn::Index{7}, nn::Index{300}, nn::Index{24576}, nn::Index{24577}}) {
    nn::ParallelOptions b = nn::ForBatch(o, total);
    b.threads = 2;
    std::vector<nn::Index> per_slot(static_cast<size_t>(b.slots), 0);
    std::vector<int> seen(static_cast<size_t>(total), 0);
    nn::ForEachSlotChunk(total, b, [&](int, int slot, nn::Index begin, nn::Index count) {
      EXPECT_LE(count, o.chunk_size);
      per_slot[static_cast<size_t>(slot)] += count;
      for (nn::Index i = begin; i < begin + count; ++i) {
        ++seen[static_cast<size_t>(i)];
        EXPECT_EQ(nn::SlotOf(i, total, b.slots), slot) << i;
      }
    });
    for (int v : seen) ASSERT_EQ(v, 1) << "every sample exactly once (total " << total << ")";
    const auto [lo, hi] = std::minmax_element(per_slot.begin(), per_slot.end());
    EXPECT_LE(*hi - *lo, 1) << "slots differ by one sample at most (total " << total << ")";
  }
}

// Three Full-variant updates (STAR, L_con against pi_ref, the adaptive-KL rate): the final
// checkpoint (weights, Adam moments, PACE state) and every statistic are the same bits in one
// process with 1 or 2 threads and over 2 or 3 MPI ranks with 1 or 2 threads each.
TEST(LearnerRanksTest, TwoAndThreeRanksGiveTheOneProcessBits) {
  ASSERT_TRUE(LearnerRanks::Available()) << "built without MPI (libopenmpi-dev)";
  rgmt::testing::TempDir dir;
  // 24 samples per mini-batch in chunks of 5: 5 slots, split 2 + 3 and 1 + 2 + 2 over ranks.
  constexpr int kChunk = 5;
  const std::string one = RunProbe(dir, 0, 1, kChunk);
  ASSERT_FALSE(one.empty());
  EXPECT_NE(one.find("update 3 "), std::string::npos);
  EXPECT_EQ(RunProbe(dir, 0, 2, kChunk), one) << "2 threads";
  EXPECT_EQ(RunProbe(dir, 2, 1, kChunk), one) << "2 ranks x 1 thread";
  EXPECT_EQ(RunProbe(dir, 2, 2, kChunk), one) << "2 ranks x 2 threads";
  EXPECT_EQ(RunProbe(dir, 3, 1, kChunk), one) << "3 ranks x 1 thread";
  // Another slot layout is another sum order: the check above is not vacuous.
  EXPECT_NE(RunProbe(dir, 0, 1, 24), one) << "one slot per mini-batch gave the same bits as five";
}

}  // namespace
}  // namespace rgmt::learner
