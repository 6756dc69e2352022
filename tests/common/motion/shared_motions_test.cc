// Imports every reference CSV of the workplace (../shared/motions/g1: srb/ at 50 Hz, lafan1/
// at 30 Hz), read in place, never copied. Where that folder is absent the same checks run on
// the shipped CSVs instead, so the test always tests something.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "common/motion/import.h"
#include "common/motion/library.h"
#include "common/motion/stats.h"
#include "common/motion/synthetic.h"
#include "common/util/files.h"
#include "tests/common/motion/motion_testing.h"
#include "tests/testing/testing.h"

namespace rgmt::motion {
namespace {

struct Folder {
  std::string path;
  double fps;
  std::string source;
};

std::vector<Folder> Folders() {
  const std::string shared = rgmt::testing::SharedMotionsDir();
  if (shared.empty()) return {{AssetPath("motions"), 50, kSyntheticSource}};
  return {{shared + "/srb", 50, "srb"}, {shared + "/lafan1", 30, "lafan1"}};
}

std::vector<std::string> Csvs(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".csv") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(SharedMotionsTest, EveryCsvImports) {
  Importer importer(motion_testing::G1());
  MotionLibrary lib = NewLibrary(10.0);
  int files = 0;
  for (const Folder& folder : Folders()) {
    const ImportOptions options =
        ImportOptions::FromConfig(config::MotionConfig(), folder.fps, folder.source);
    for (const std::string& path : Csvs(folder.path)) {
      StatusOr<Motion> m = importer.ImportCsvFile(path, options);
      ASSERT_TRUE(m.ok()) << m.status().ToString();
      ++files;
      EXPECT_EQ(m->num_frames(), ResampledFrameCount(m->source_frames(), folder.fps, 50)) << path;
      EXPECT_GE(m->source_frames(), 2) << path;
      int clip_frames = 0;
      for (const Clip& c : m->clips()) {
        EXPECT_LE(c.num_frames(), 500) << path;
        clip_frames += c.num_frames();
      }
      EXPECT_EQ(clip_frames, m->num_frames()) << path;
      ASSERT_TRUE(AddMotion(std::move(*m), &lib).ok());
    }
  }
  EXPECT_GE(files, 5);
  rgmt::testing::TempDir dir;
  const std::string out = dir.File("all.motionlib");
  ASSERT_TRUE(WriteLibrary(out, lib).ok());
  StatusOr<MotionLibrary> back = ReadLibrary(out);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  const std::vector<ClipStats> stats = ComputeLibraryStats(*back, 0.05);
  EXPECT_EQ(stats.size(), AllClips(*back).size());
  for (const ClipStats& s : stats) {
    EXPECT_GE(s.airborne_ratio, 0) << s.motion;
    EXPECT_LE(s.airborne_ratio, 1) << s.motion;
    EXPECT_GE(s.root_lin_speed_peak, s.root_lin_speed_p99) << s.motion;
    EXPECT_GE(s.joint_speed_peak, s.joint_speed_p99) << s.motion;
  }
}

TEST(SharedMotionsTest, KnownFrameCountsWhenPresent) {
  const std::string shared = rgmt::testing::SharedMotionsDir();
  Importer importer(motion_testing::G1());
  // the README's figures; the shipped walk_in_place stands in without the shared folder
  const std::string path = shared.empty() ? AssetPath("motions/walk_in_place.csv")
                                          : shared + "/lafan1/walk1_subject1.csv";
  const double fps = shared.empty() ? 50 : 30;
  StatusOr<Motion> m =
      importer.ImportCsvFile(path, ImportOptions::FromConfig(config::MotionConfig(), fps, "x"));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->source_frames(), shared.empty() ? 300 : 7840);
  EXPECT_EQ(m->num_frames(), shared.empty() ? 300 : 13066);
  EXPECT_EQ(m->clips_size(), shared.empty() ? 1 : 27);
}

}  // namespace
}  // namespace rgmt::motion
