#include "common/util/flags.h"

#include <gtest/gtest.h>

namespace rgmt {
namespace {

TEST(FlagsTest, ParsesEveryKind) {
  std::string out;
  int64_t n = 3;
  double x = 0.5;
  bool realtime = true, verbose = false;
  std::vector<std::string> sets, files;
  FlagParser p("t", "d");
  p.AddString("o", &out, "output", true);
  p.AddInt("seeds", &n, "seeds");
  p.AddDouble("fps", &x, "fps");
  p.AddBool("realtime", &realtime, "rt");
  p.AddBool("verbose", &verbose, "v");
  p.AddRepeated("set", &sets, "override");
  p.SetPositionals("FILE", &files, "inputs", 1);
  ASSERT_TRUE(p.Parse({"a.csv", "-o", "lib", "--seeds=7", "--fps", "30", "--no-realtime",
                       "--verbose", "--set", "a=1", "--set=b=2", "b.csv"})
                  .ok());
  EXPECT_EQ(out, "lib");
  EXPECT_EQ(n, 7);
  EXPECT_DOUBLE_EQ(x, 30);
  EXPECT_FALSE(realtime);
  EXPECT_TRUE(verbose);
  EXPECT_EQ(sets, (std::vector<std::string>{"a=1", "b=2"}));
  EXPECT_EQ(files, (std::vector<std::string>{"a.csv", "b.csv"}));
}

TEST(FlagsTest, ErrorsNameTheFlag) {
  std::string out;
  double x = 0;
  FlagParser p("t", "d");
  p.AddString("o", &out, "output", true);
  p.AddDouble("fps", &x, "fps");
  EXPECT_EQ(p.Parse({"--fps", "abc", "-o", "x"}).message(), "--fps (abc) must be a finite number");
  FlagParser q("t", "d");
  q.AddString("o", &out, "output", true);
  EXPECT_EQ(q.Parse({}).message(), "--o is required");
  FlagParser r("t", "d");
  EXPECT_EQ(r.Parse({"--fsp", "1"}).message(), "unknown flag --fsp (see --help)");
  FlagParser s("t", "d");
  EXPECT_NE(s.Parse({"stray"}).message().find("unexpected argument 'stray'"), std::string::npos);
}

TEST(FlagsTest, HelpSkipsRequiredAndListsFlags) {
  std::string out;
  FlagParser p("rgmt x -o FILE", "Does x.");
  p.AddString("o", &out, "output file", true);
  ASSERT_TRUE(p.Parse({"--help"}).ok());
  EXPECT_TRUE(p.help_requested());
  EXPECT_NE(p.Help().find("--o STR"), std::string::npos);
  EXPECT_NE(p.Help().find("output file (required)"), std::string::npos);
}

}  // namespace
}  // namespace rgmt
