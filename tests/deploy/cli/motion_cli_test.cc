// Runs the built `rgmt motion ...` binary: exit codes, messages, and that bad input never
// leaves an output file behind.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

class MotionCliTest : public ::testing::Test {
 protected:
  // Runs `rgmt ARGS` (a shell word list) with stdout and stderr captured.
  Result Rgmt(const std::string& args) {
    const std::string out = dir_.File("stdout.txt");
    const std::string err = dir_.File("stderr.txt");
    const std::string cmd = testing::BinPath("rgmt") + " " + args + " >" + out + " 2>" + err;
    const int rc = std::system(cmd.c_str());
    Result r;
    r.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    r.out = ReadFile(out).ok() ? *ReadFile(out) : "";
    r.err = ReadFile(err).ok() ? *ReadFile(err) : "";
    return r;
  }

  // The first `n` lines of the shipped stand.csv.
  static std::vector<std::string> GoodLines(int n = 5) {
    std::istringstream in(*ReadFile(AssetPath("motions/stand.csv")));
    std::vector<std::string> lines;
    std::string line;
    while (static_cast<int>(lines.size()) < n && std::getline(in, line)) lines.push_back(line);
    return lines;
  }

  // Writes `lines` to dir/name and returns its path.
  std::string Csv(const std::string& name, const std::vector<std::string>& lines) {
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    const std::string path = dir_.File(name);
    testing::WriteText(path, text);
    return path;
  }

  // GoodLines with column `column` (1-based) of line `line` (1-based) replaced.
  std::string CsvWith(const std::string& name, int line, int column, const std::string& value) {
    std::vector<std::string> lines = GoodLines();
    std::string& row = lines[line - 1];
    size_t begin = 0;
    for (int c = 1; c < column; ++c) begin = row.find(',', begin) + 1;
    size_t end = row.find(',', begin);
    if (end == std::string::npos) end = row.size();
    row = row.substr(0, begin) + value + row.substr(end);
    return Csv(name, lines);
  }

  std::string Lib() const { return dir_.File("out.motionlib"); }

  testing::TempDir dir_;
};

TEST_F(MotionCliTest, Help) {
  Result r = Rgmt("motion --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("import"), std::string::npos);
  for (const char* sub : {"import", "inspect", "generate"}) {
    r = Rgmt(std::string("motion ") + sub + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_NE(r.out.find(std::string("usage: rgmt motion ") + sub), std::string::npos) << r.out;
  }
  EXPECT_EQ(Rgmt("motion").code, 2);
  r = Rgmt("motion frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown subcommand 'frobnicate'"), std::string::npos);
}

struct BadCase {
  const char* name;
  int line;
  int column;
  const char* value;
  const char* message;  // after "rgmt motion import: PATH"
};

TEST_F(MotionCliTest, BadInputExitsTwoNamingFileLineAndColumnAndWritesNothing) {
  const BadCase cases[] = {
      {"nan", 3, 9, "NaN", ":3: column 9 is NaN"},
      {"inf", 2, 1, "-inf", ":2: column 1 is -Inf"},
      {"text", 4, 12, "abc", ":4: column 12 is not a number ('abc')"},
      {"short", 2, 36, "", ":2: column 36 is empty"},
      {"zero_quat", 5, 7, "0", ":5: columns 4-7 (root quaternion x y z w) are all zero"},
      {"long_quat", 1, 7, "2",
       ":1: columns 4-7 (root quaternion x y z w) have norm 2.000, must be "
       "within 0.1 of 1"},
      {"knee", 2, 11, "-1.5",
       ":2: column 11 (left_knee_joint) is -1.500 rad, outside the range "
       "[-0.087, 2.880] by more than 0.5 rad"},
  };
  for (const BadCase& c : cases) {
    const std::string path = CsvWith(std::string(c.name) + ".csv", c.line, c.column, c.value);
    const Result r = Rgmt("motion import " + path + " -o " + Lib());
    EXPECT_EQ(r.code, 2) << c.name;
    EXPECT_EQ(r.err, "rgmt motion import: " + path + c.message + "\n") << c.name;
    EXPECT_FALSE(fs::exists(Lib())) << c.name;
  }
}

TEST_F(MotionCliTest, WrongColumnCount) {
  std::vector<std::string> lines = GoodLines();
  lines[1] += ",0.5";
  const std::string path = Csv("wide.csv", lines);
  const Result r = Rgmt("motion import " + path + " -o " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rgmt motion import: " + path + ":2: expected 36 columns, found 37\n");
  EXPECT_FALSE(fs::exists(Lib()));
}

TEST_F(MotionCliTest, EmptyFile) {
  const std::string path = Csv("empty.csv", {});
  const Result r = Rgmt("motion import " + path + " -o " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rgmt motion import: " + path + ": file is empty (no frames)\n");
  EXPECT_FALSE(fs::exists(Lib()));
}

TEST_F(MotionCliTest, FpsMustBePositive) {
  const std::string path = Csv("good.csv", GoodLines());
  for (const char* fps : {"0", "-30"}) {
    const Result r = Rgmt("motion import " + path + " --fps " + fps + " -o " + Lib());
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, std::string("rgmt motion import: --fps (") + fps + ") must be > 0\n");
    EXPECT_FALSE(fs::exists(Lib()));
  }
  const Result r = Rgmt("motion import " + path + " --fps abc -o " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--fps (abc) must be a finite number"), std::string::npos);
}

TEST_F(MotionCliTest, MissingInputAndMissingOutputFlag) {
  Result r = Rgmt("motion import " + dir_.File("nope.csv") + " -o " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rgmt motion import: " + dir_.File("nope.csv") + ": no such file or folder\n");
  r = Rgmt("motion import " + Csv("good.csv", GoodLines()));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rgmt motion import: --o is required\n");
  EXPECT_FALSE(fs::exists(Lib()));
}

TEST_F(MotionCliTest, OneBadFileAmongGoodOnesWritesNothing) {
  const std::string good = Csv("good.csv", GoodLines());
  const std::string bad = CsvWith("bad.csv", 2, 20, "nan");
  const Result r = Rgmt("motion import " + good + " " + bad + " -o " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rgmt motion import: " + bad + ":2: column 20 is NaN\n");
  EXPECT_FALSE(fs::exists(Lib()));
  for (const auto& e : fs::directory_iterator(dir_.path())) {
    EXPECT_EQ(e.path().string().find("motionlib"), std::string::npos) << e.path();
  }
}

TEST_F(MotionCliTest, FailedAppendLeavesTheLibraryAsItWas) {
  const std::string good = Csv("good.csv", GoodLines());
  ASSERT_EQ(Rgmt("motion import " + good + " -o " + Lib()).code, 0);
  const std::string before = *ReadFile(Lib());
  const Result r = Rgmt("motion import " + CsvWith("bad.csv", 1, 8, "x") + " --append -o " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(*ReadFile(Lib()), before);
  // the same name twice is refused too
  const Result dup = Rgmt("motion import " + good + " --append -o " + Lib());
  EXPECT_EQ(dup.code, 2);
  EXPECT_EQ(dup.err,
            "rgmt motion import: " + good + ": library already holds a motion named 'good'\n");
  EXPECT_EQ(*ReadFile(Lib()), before);
}

TEST_F(MotionCliTest, ImportThenInspectListsTheClips) {
  const std::string shipped = AssetPath("motions");
  Result r = Rgmt("motion import " + shipped + " --source synthetic -o " + Lib());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("wrote " + Lib() + ": 5 motions, 5 clips"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frames/s"), std::string::npos);
  // a second, longer motion appended: 30 s at 30 Hz -> clips of 10, 10, 10 s
  std::vector<std::string> lines = GoodLines(1);
  lines.resize(901, lines[0]);
  r = Rgmt("motion import " + Csv("long_stand.csv", lines) +
           " --fps 30 --source test --append -o " + Lib());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("long_stand, 901 frames at 30 Hz -> 1501 at 50 Hz (30.02 s), 4 clips"),
            std::string::npos)
      << r.out;

  r = Rgmt("motion inspect " + Lib());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find(Lib() + ": 6 motions, 9 clips"), std::string::npos) << r.out;
  for (const char* name :
       {"arm_swing", "small_jump", "squat", "stand", "walk_in_place", "long_stand"}) {
    EXPECT_NE(r.out.find(name), std::string::npos) << name;
  }
  EXPECT_NE(r.out.find("airborne"), std::string::npos);
  EXPECT_NE(r.out.find("joint_v_p99"), std::string::npos);
  EXPECT_NE(r.out.find("per source"), std::string::npos);

  r = Rgmt("motion inspect " + Lib() + " --format csv");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1 + 9);
  EXPECT_EQ(r.out.rfind("motion,clip,source,start_frame,num_frames,duration_s,root_v_peak", 0), 0u);
  EXPECT_NE(r.out.find("long_stand,3,test,1500,1,0.0200,"), std::string::npos) << r.out;

  r = Rgmt("motion inspect " + Lib() + " --format json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("{\"library\": ", 0), 0u);
  EXPECT_NE(r.out.find("\"motion\": \"small_jump\", \"clip\": 0, \"source\": \"synthetic\""),
            std::string::npos);

  r = Rgmt("motion inspect " + Lib() + " --format xml");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rgmt motion inspect: --format (xml) must be table, csv or json\n");
}

TEST_F(MotionCliTest, InspectRefusesACorruptedLibrary) {
  ASSERT_EQ(Rgmt("motion import " + Csv("good.csv", GoodLines()) + " -o " + Lib()).code, 0);
  std::string bytes = *ReadFile(Lib());
  bytes[bytes.size() - 10] ^= 1;
  testing::WriteText(Lib(), bytes);
  Result r = Rgmt("motion inspect " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rgmt motion inspect: " + Lib() + ": checksum mismatch (file corrupted)\n");
  testing::WriteText(Lib(), bytes.substr(0, bytes.size() / 3));
  r = Rgmt("motion inspect " + Lib());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(Lib() + ": truncated"), std::string::npos) << r.err;
  r = Rgmt("motion inspect " + dir_.File("missing.motionlib"));
  EXPECT_EQ(r.code, 2);
}

TEST_F(MotionCliTest, GenerateWritesTheShippedMotions) {
  const std::string out = dir_.File("gen");
  Result r = Rgmt("motion generate -o " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* name : {"stand", "squat", "walk_in_place", "arm_swing", "small_jump"}) {
    EXPECT_TRUE(fs::is_regular_file(out + "/" + name + ".csv")) << name;
    EXPECT_NE(r.out.find(out + "/" + name + ".csv"), std::string::npos) << name;
  }
  r = Rgmt("motion import " + out + " --source synthetic -o " + Lib());
  EXPECT_EQ(r.code, 0) << r.err;
}

}  // namespace
}  // namespace rgmt::deploy
