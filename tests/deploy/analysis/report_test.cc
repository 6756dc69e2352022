// `rgmt report` end to end: a short run, its HTML page rendered by headless Chromium
// (Debian's chromium), whose inline check must find every chart with data.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>

#include "common/config/config.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "deploy/launch/trainer.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

const std::string kConfig = std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto";

std::string Text(const std::string& path) {
  StatusOr<std::string> t = ReadFile(path);
  return t.ok() ? *t : "";
}

int Shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(ReportTest, ChromiumRendersEveryChartWithData) {
  testing::TempDir dir;
  const std::string run = dir.File("s1");
  // Updates with an evaluation after each, so the training-dynamics chart has points.
  TrainOptions o;
  o.config = config::LoadRunConfig(
                 kConfig, {"runtime.num_actors=1", "runtime.envs_per_actor=4", "ppo.horizon=24",
                           "runtime.threads=1", "runtime.checkpoint_every=1",
                           "eval.every_updates=1", "eval.clips_per_set=1"})
                 .value();
  o.run_dir = run;
  o.iterations = 4;  // 96 steps: untrained policies fall (episodes end) within 2 s
  ASSERT_TRUE(TrainInProcess(o).ok());
  // A stratification, so the table has both sets (an untrained policy masters nothing).
  {
    auto db = store::RunDb::Open(run + "/run.db", store::Mode::kReadWrite).value();
    auto clips = db->ListClips().value();
    for (size_t i = 0; i < clips.size(); ++i)
      clips[i].set = i < 3 ? store::ClipSet::kMastered : store::ClipSet::kChallenging;
    ASSERT_TRUE(db->UpsertClips(clips).ok());
  }
  // A short Stage II (Full: PACE + STAR) from it, on those sets, for the STAR pool chart.
  const std::string run2 = dir.File("s2");
  {
    std::filesystem::create_directories(run2);
    std::filesystem::copy_file(run + "/run.db", run2 + "/run.db");
    TrainOptions o2 = o;
    o2.config.set_stage(config::STAGE_2);
    o2.config.set_variant(config::FULL);
    o2.run_dir = run2;
    o2.iterations = 2;
    o2.from_checkpoint = run + "/checkpoints/latest.rgmtw";
    const Status trained = TrainInProcess(o2);
    ASSERT_TRUE(trained.ok()) << trained.message();
  }
  const std::string html = dir.File("report.html");
  ASSERT_EQ(Shell(testing::BinPath("rgmt") + " report " + run + " " + run2 + " --checkpoint base=" +
                  run + "/checkpoints/ckpt_000001.rgmtw --checkpoint final=" + run +
                  "/checkpoints/latest.rgmtw --seeds 1 -o " + html + " > " + dir.File("out.txt") +
                  " 2>&1"),
            0)
      << Text(dir.File("out.txt"));
  const std::string page = ReadFile(html).value();
  EXPECT_NE(page.find("Generalist (3 clips)"), std::string::npos);
  EXPECT_NE(page.find("Specialist (2 clips)"), std::string::npos);
  EXPECT_NE(page.find("STAR pool size |P|"), std::string::npos)
      << "the Full run's STAR pool is not charted";
  // The page needs no network: nothing is fetched from a URL (the SVG namespace is a name).
  for (const char* fetch : {"src=\"http", "href=\"http", "url(http", "src='http", "href='http"}) {
    EXPECT_EQ(page.find(fetch), std::string::npos) << fetch;
  }

  const std::string dom = dir.File("dom.html");
  // The best / worst clip videos are embedded (no file left beside the page).
  size_t videos = 0;
  for (size_t p = page.find("data:video/webm;base64,"); p != std::string::npos;
       p = page.find("data:video/webm;base64,", p + 1)) {
    ++videos;
  }
  EXPECT_EQ(videos, 2u);
  EXPECT_NE(page.find("best: "), std::string::npos);
  EXPECT_NE(page.find("worst: "), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(html + ".best.webm"));
  // --virtual-time-budget lets the page's asynchronous work (video decoding) run before the
  // DOM is dumped.
  ASSERT_EQ(
      Shell("timeout 120 chromium --headless --disable-gpu --no-sandbox "
            "--disable-background-networking "
            "--disable-component-update --no-first-run --autoplay-policy=no-user-gesture-required "
            "--virtual-time-budget=15000 --user-data-dir=" +
            dir.File("chrome") + " --dump-dom file://" + html + " > " + dom + " 2>/dev/null"),
      0)
      << "headless chromium failed (is Debian's chromium installed? deploy/install-deps.sh "
         "installs it)";
  const std::string rendered = ReadFile(dom).value();
  // 6 learning curves + the STAR pool + 2 training-dynamics charts + trade-off + heatmap, 2
  // table rows.
  EXPECT_NE(rendered.find("charts=11 empty=0 rows=2"), std::string::npos)
      << rendered.substr(rendered.find("id=\"rgmt-check\""), 200);
  // Both videos decoded in Chromium (videoWidth > 0 once their data loaded).
  EXPECT_NE(rendered.find("videos=2 loaded=2"), std::string::npos)
      << rendered.substr(rendered.find("id=\"rgmt-videos\""), 100);
}

TEST(ReportTest, AMissingRunIsBadInput) {
  testing::TempDir dir;
  EXPECT_EQ(Shell(testing::BinPath("rgmt") + " report " + dir.File("nope") + " --config " +
                  kConfig + " -o " + dir.File("r.html") + " 2> " + dir.File("err.txt")),
            2);
  EXPECT_NE(Text(dir.File("err.txt")).find("nope/run.db"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir.File("r.html")));
}

}  // namespace
}  // namespace rgmt::deploy
