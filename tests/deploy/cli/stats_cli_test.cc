// `rgmt stats` on a real run database, through the real binary.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "common/config/config.h"
#include "common/util/files.h"
#include "deploy/launch/trainer.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

// Runs `command`, returns its stdout; *rc receives the exit code.
std::string RunCommand(const std::string& command, int* rc) {
  std::string out;
  FILE* p = popen((command + " 2>/dev/null").c_str(), "r");
  std::array<char, 4096> buf;
  while (p != nullptr && fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int status = p != nullptr ? pclose(p) : -1;
  *rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

TEST(StatsCliTest, QueriesARunDatabase) {
  testing::TempDir dir;
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(
      std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto",
      {"runtime.num_actors=1", "runtime.envs_per_actor=4", "ppo.horizon=8", "runtime.threads=1"});
  ASSERT_TRUE(cfg.ok());
  TrainOptions o;
  o.config = *cfg;
  o.run_dir = dir.path();
  o.iterations = 2;
  ASSERT_TRUE(TrainInProcess(o).ok());
  const std::string rgmt = testing::BinPath("rgmt") + " stats ";
  const std::string db = " --db " + dir.File("run.db");
  int rc = 0;
  const std::string its = RunCommand(rgmt + "iterations" + db + " --format csv", &rc);
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(its.rfind("iteration,samples_per_s,", 0), 0u) << its;
  EXPECT_EQ(std::count(its.begin(), its.end(), '\n'), 3);  // header + 2 updates
  const std::string bins =
      RunCommand(rgmt + "bins" + db + " --format json --role acquisition", &rc);
  EXPECT_EQ(rc, 0);
  EXPECT_NE(bins.find("\"probability\":"), std::string::npos) << bins;
  const std::string clips = RunCommand(rgmt + "clips" + db, &rc);
  EXPECT_EQ(rc, 0);
  EXPECT_NE(clips.find("walk_in_place"), std::string::npos);
  EXPECT_NE(clips.find("unassigned"), std::string::npos);
  RunCommand(rgmt + "bogus" + db, &rc);
  EXPECT_EQ(rc, 2);
  RunCommand(rgmt + "bins --db " + dir.File("missing.db"), &rc);
  EXPECT_EQ(rc, 2);

  // A truncated copy of the database (a disk that filled, a copy cut short) and one with its
  // pages overwritten: refused with exit 2 and a message naming the file, never a crash, and
  // never exit 0 with rows other than the whole database's (a query that reads only intact
  // pages may answer).
  const std::string whole = ReadFile(dir.File("run.db")).value();
  ASSERT_GT(whole.size(), 8192u);
  ASSERT_TRUE(WriteFileAtomic(dir.File("truncated.db"), whole.substr(0, whole.size() / 2)).ok());
  std::string damaged = whole;
  for (size_t i = 4096; i < damaged.size(); i += 97)
    damaged[i] = static_cast<char>(damaged[i] ^ 0x5a);
  ASSERT_TRUE(WriteFileAtomic(dir.File("damaged.db"), damaged).ok());
  int refused = 0;
  for (const char* name : {"truncated.db", "damaged.db"}) {
    for (const char* what : {"iterations", "bins", "clips", "actors"}) {
      const std::string query = std::string(what) + " --format csv --db ";
      int whole_rc = -1;
      const std::string want = RunCommand(rgmt + query + db.substr(6), &whole_rc);
      ASSERT_EQ(whole_rc, 0) << what;
      const int status = std::system(
          (rgmt + query + dir.File(name) + " >" + dir.File("out.txt") + " 2>" + dir.File("err.txt"))
              .c_str());
      ASSERT_TRUE(WIFEXITED(status)) << name << " " << what << ": killed by a signal";
      const int code = WEXITSTATUS(status);
      const std::string err = ReadFile(dir.File("err.txt")).value();
      if (code == 0) {
        EXPECT_EQ(ReadFile(dir.File("out.txt")).value(), want)
            << name << " " << what << ": exit 0 with rows the database does not hold";
        continue;
      }
      ++refused;
      EXPECT_EQ(code, 2) << name << " " << what << ": " << err;
      EXPECT_NE(err.find(dir.File(name)), std::string::npos) << name << " " << what << ": " << err;
    }
  }
  EXPECT_GT(refused, 0) << "no damaged copy was refused";
}

}  // namespace
}  // namespace rgmt::deploy
