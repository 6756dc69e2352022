// The report's chart axes (deploy/analysis/svg.h): ticks at round values, a log axis for rates, and
// single-point series as labelled markers.
#include "deploy/analysis/svg.h"

#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>
#include <vector>

namespace rgmt::deploy::svg {
namespace {

// The labels of the ticks of one axis class ("x-tick" / "y-tick") in a chart.
std::vector<std::string> TickLabels(const std::string& svg, const std::string& cls) {
  std::vector<std::string> out;
  const std::regex re("<text class=\"" + cls + "\"[^>]*>([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator();
       ++it) {
    out.push_back((*it)[1]);
  }
  return out;
}

// True when v = m x 10^k with m in {1, 2, 5}.
bool IsRoundStep(double v) {
  const double m = v / std::pow(10.0, std::floor(std::log10(v) + 1e-9));
  return std::abs(m - 1) < 1e-9 || std::abs(m - 2) < 1e-9 || std::abs(m - 5) < 1e-9;
}

TEST(SvgTicks, LinearTicksAreRoundStepsCoveringTheData) {
  struct Range {
    double lo, hi;
  };
  for (const Range r : {Range{1, 30}, Range{0, 1}, Range{-0.37, 0.81}, Range{1.3e-5, 1.6e-5},
                        Range{95, 2249}, Range{0.012, 0.015}, Range{-4, -3}}) {
    const Ticks t = NiceTicks(r.lo, r.hi);
    ASSERT_GE(t.values.size(), 2u) << r.lo << " " << r.hi;
    EXPECT_LE(t.values.size(), 7u) << r.lo << " " << r.hi;
    EXPECT_TRUE(IsRoundStep(t.step)) << t.step;
    EXPECT_LE(t.lo, r.lo);
    EXPECT_GE(t.hi, r.hi);
    EXPECT_LT(t.lo, r.lo + t.step * (1 + 1e-9)) << "the domain is the ticks around the data";
    for (double v : t.values) EXPECT_NEAR(v / t.step, std::round(v / t.step), 1e-6) << v;
  }
  // The examples: an update axis 1..30 and a rate 1.3e-5 .. 1.6e-5.
  EXPECT_EQ(NiceTicks(1, 30).step, 5);
  EXPECT_EQ(TickLabel(NiceTicks(1, 30).values[1], 5), "5");
  const Ticks lr = NiceTicks(1.3e-5, 1.6e-5);
  EXPECT_NEAR(lr.step, 5e-7, 1e-15);
  EXPECT_EQ(TickLabel(lr.values[0], lr.step), "1.3e-5");
  EXPECT_EQ(TickLabel(lr.values[1], lr.step), "1.35e-5");
  EXPECT_EQ(TickLabel(0.25, 0.05), "0.25");
  EXPECT_EQ(TickLabel(1500, 500), "1500");
  EXPECT_EQ(TickLabel(0, 0.2), "0");
  EXPECT_EQ(TickLabel(-0.4, 0.2), "-0.4");
}

TEST(SvgTicks, LogTicksAreDecadesWithTwoAndFiveWhenTheRangeIsShort) {
  const Ticks t = LogTicks(1.2e-5, 8e-4);
  EXPECT_TRUE(t.log);
  EXPECT_DOUBLE_EQ(t.lo, 1e-5);
  EXPECT_NEAR(t.hi, 1e-3, 1e-18);
  ASSERT_EQ(t.values.size(), 7u);  // 1, 2, 5 e-5, 1, 2, 5 e-4, 1e-3
  EXPECT_EQ(TickLabel(t.values[1], t.values[1]), "2e-5");
  const Ticks wide = LogTicks(1e-6, 0.5);
  for (double v : wide.values) EXPECT_NEAR(std::log10(v), std::round(std::log10(v)), 1e-9) << v;
}

TEST(SvgLineChart, AxisLabelsAreRoundAndTheRateAxisIsLog) {
  Series s{"run", {}, {}};
  for (int i = 1; i <= 30; ++i) {
    s.x.push_back(i);
    s.y.push_back(1e-3 * std::pow(0.8, i));
  }
  const std::string linear = LineChart("lr", "update", "lr", {s});
  for (const std::string& label : TickLabels(linear, "x-tick")) {
    EXPECT_TRUE(std::regex_match(label, std::regex("[0-9]+"))) << label;
    EXPECT_EQ(std::stoi(label) % 5, 0) << label;
  }
  const std::string log = LineChart("lr", "update", "lr", {s}, {.log_y = true});
  const std::vector<std::string> y = TickLabels(log, "y-tick");
  ASSERT_FALSE(y.empty());
  for (const std::string& label : y)
    EXPECT_TRUE(std::regex_match(label, std::regex("[125]e-[0-9]+|0\\.00[125]"))) << label;
  EXPECT_NE(log.find("lr (log)"), std::string::npos);
}

TEST(SvgLineChart, ASinglePointIsAMarkerWithItsValue) {
  const std::string svg =
      LineChart("eval", "update", "success", {Series{"generalist", {50}, {0.75}}});
  EXPECT_NE(svg.find("class=\"marker\""), std::string::npos) << svg;
  EXPECT_NE(svg.find(">0.75</text>"), std::string::npos) << svg;
  EXPECT_EQ(svg.find("<path"), std::string::npos) << "no zero-length line";
  EXPECT_NE(svg.find("data-points=\"1\""), std::string::npos);
}

}  // namespace
}  // namespace rgmt::deploy::svg
