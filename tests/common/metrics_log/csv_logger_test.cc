#include "common/metrics_log/csv_logger.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::metrics_log {
namespace {

using Row = std::vector<std::pair<std::string, double>>;

std::string Contents(const CsvLogger& csv) { return *ReadFile(csv.path()); }

TEST(CsvLoggerTest, HeaderFromFirstRowAndEmptyCells) {
  testing::TempDir dir;
  auto csv = CsvLogger::Open(dir.File("run"));
  ASSERT_TRUE(csv.ok()) << csv.status().ToString();
  EXPECT_EQ((*csv)->path(), dir.File("run") + "/metrics.csv");
  EXPECT_FALSE((*csv)->resumed());
  ASSERT_TRUE((*csv)->WriteRow(0, 10.5, {{"loss", 1.0 / 3.0}, {"reward", 123456789.0}}).ok());
  EXPECT_EQ(Contents(**csv), "step,wall_time,loss,reward\n0,10.500000,0.333333333,123456789\n");
  ASSERT_TRUE((*csv)->WriteRow(1, 11.25, {{"reward", 1e-10}}).ok());
  ASSERT_TRUE((*csv)->WriteRow(2, 12.0, {{"reward", std::nan("")}, {"loss", -0.5}}).ok());
  EXPECT_EQ(Contents(**csv),
            "step,wall_time,loss,reward\n0,10.500000,0.333333333,123456789\n"
            "1,11.250000,,1e-10\n2,12.000000,-0.5,nan\n");
  EXPECT_EQ((*csv)->tags(), (std::vector<std::string>{"loss", "reward"}));
  ASSERT_TRUE((*csv)->Close().ok());
  EXPECT_EQ((*csv)->WriteRow(3, 13.0, {{"loss", 1.0}}).code(), StatusCode::kFailedPrecondition);
}

// What the report and the tests read back: one column beside the steps; an empty cell is
// NaN, a torn last line is skipped, a missing column or file is kNotFound.
TEST(CsvLoggerTest, ReadMetricsColumnReadsWhatWasWritten) {
  testing::TempDir dir;
  auto csv = CsvLogger::Open(dir.File("run"));
  ASSERT_TRUE(csv.ok());
  ASSERT_TRUE((*csv)->WriteRow(1, 10.0, {{"loss", 0.5}, {"star/pool", 12}}).ok());
  ASSERT_TRUE((*csv)->WriteRow(2, 11.0, {{"star/pool", 73}}).ok());
  ASSERT_TRUE((*csv)->Close().ok());
  {
    StatusOr<std::string> text = ReadFile((*csv)->path());
    ASSERT_TRUE(text.ok());
    testing::WriteText((*csv)->path(), *text + "3,12.0,0.2,");  // a writer killed mid-row
  }
  StatusOr<MetricsColumn> pool = ReadMetricsColumn(dir.File("run"), "star/pool");
  ASSERT_TRUE(pool.ok()) << pool.status().message();
  EXPECT_EQ(pool->steps, (std::vector<double>{1, 2}));
  EXPECT_EQ(pool->values, (std::vector<double>{12, 73}));
  StatusOr<MetricsColumn> loss = ReadMetricsColumn(dir.File("run"), "loss");
  ASSERT_TRUE(loss.ok());
  ASSERT_EQ(loss->values.size(), 2u);
  EXPECT_EQ(loss->values[0], 0.5);
  EXPECT_TRUE(std::isnan(loss->values[1]));
  EXPECT_EQ(ReadMetricsColumn(dir.File("run"), "nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(ReadMetricsColumn(dir.File("absent"), "loss").status().code(), StatusCode::kNotFound);
}

TEST(CsvLoggerTest, BadRowsAreErrorsAndWriteNothing) {
  testing::TempDir dir;
  auto csv = CsvLogger::Open(dir.path());
  ASSERT_TRUE(csv.ok());
  CsvLogger& c = **csv;
  EXPECT_EQ(c.WriteRow(0, 1.0, {}).code(), StatusCode::kInvalidArgument);
  const Status comma = c.WriteRow(0, 1.0, {{"a,b", 1.0}});
  EXPECT_EQ(comma.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(comma.message().find("step 0: tag \"a,b\" must be"), std::string::npos)
      << comma.message();
  EXPECT_EQ(c.WriteRow(0, 1.0, {{"", 1.0}}).code(), StatusCode::kInvalidArgument);
  const Status twice = c.WriteRow(0, 1.0, {{"a", 1.0}, {"a", 2.0}});
  EXPECT_NE(twice.message().find("tag \"a\" appears twice"), std::string::npos) << twice.message();
  EXPECT_TRUE(c.tags().empty());
  EXPECT_EQ(Contents(c), "");

  ASSERT_TRUE(c.WriteRow(0, 1.0, {{"a", 1.0}}).ok());
  const Status unknown = c.WriteRow(1, 2.0, {{"a", 1.0}, {"b", 2.0}});
  EXPECT_EQ(unknown.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.message().find("metrics.csv: step 1: tag \"b\" is not a column"),
            std::string::npos)
      << unknown.message();
  EXPECT_EQ(Contents(c), "step,wall_time,a\n0,1.000000,1\n");
}

TEST(CsvLoggerTest, ResumeAppendsUnderTheExistingHeader) {
  testing::TempDir dir;
  {
    auto csv = CsvLogger::Open(dir.path());
    ASSERT_TRUE(csv.ok());
    ASSERT_TRUE((*csv)->WriteRow(0, 1.0, {{"a", 1.0}, {"b", 2.0}}).ok());
  }
  auto csv = CsvLogger::Open(dir.path());
  ASSERT_TRUE(csv.ok()) << csv.status().ToString();
  EXPECT_TRUE((*csv)->resumed());
  EXPECT_EQ((*csv)->tags(), (std::vector<std::string>{"a", "b"}));
  ASSERT_TRUE((*csv)->WriteRow(1, 2.0, {{"b", 20.0}, {"a", 10.0}}).ok());  // any order
  ASSERT_TRUE((*csv)->WriteRow(2, 3.0, {{"a", 100.0}}).ok());
  EXPECT_EQ(Contents(**csv),
            "step,wall_time,a,b\n0,1.000000,1,2\n1,2.000000,10,20\n2,3.000000,100,\n");
}

TEST(CsvLoggerTest, ResumeWithOtherTagsIsAnError) {
  testing::TempDir dir;
  testing::WriteText(dir.File("metrics.csv"), "step,wall_time,a,b\n0,1.0,1,2\n");
  auto csv = CsvLogger::Open(dir.path());
  ASSERT_TRUE(csv.ok());
  const Status status = (*csv)->WriteRow(1, 2.0, {{"a", 1.0}, {"c", 2.0}});
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(status.message().find("existing header step,wall_time,a,b differs from the logged "
                                  "tags a,c"),
            std::string::npos)
      << status.message();
  EXPECT_EQ((*csv)->WriteRow(1, 2.0, {{"a", 1.0}}).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(Contents(**csv), "step,wall_time,a,b\n0,1.0,1,2\n");
}

TEST(CsvLoggerTest, ResumeCutsAnIncompleteLastLine) {
  testing::TempDir dir;
  testing::WriteText(dir.File("metrics.csv"), "step,wall_time,a\n0,1.0,1\n1,2.0,");
  auto csv = CsvLogger::Open(dir.path());
  ASSERT_TRUE(csv.ok());
  ASSERT_TRUE((*csv)->WriteRow(1, 2.0, {{"a", 5.0}}).ok());
  EXPECT_EQ(Contents(**csv), "step,wall_time,a\n0,1.0,1\n1,2.000000,5\n");

  testing::TempDir fresh;
  testing::WriteText(fresh.File("metrics.csv"), "step,wall_ti");  // crash inside the header
  auto restarted = CsvLogger::Open(fresh.path());
  ASSERT_TRUE(restarted.ok());
  EXPECT_FALSE((*restarted)->resumed());
  ASSERT_TRUE((*restarted)->WriteRow(0, 1.0, {{"x", 1.0}}).ok());
  EXPECT_EQ(Contents(**restarted), "step,wall_time,x\n0,1.000000,1\n");
}

TEST(CsvLoggerTest, BadExistingHeaderIsDataLoss) {
  for (const char* header : {"time,a\n", "step,wall_time\n", "step,wall_time,a,a\n"}) {
    testing::TempDir dir;
    testing::WriteText(dir.File("metrics.csv"), header);
    const auto csv = CsvLogger::Open(dir.path());
    ASSERT_FALSE(csv.ok()) << header;
    EXPECT_EQ(csv.status().code(), StatusCode::kDataLoss);
    EXPECT_NE(csv.status().message().find("metrics.csv:1: header"), std::string::npos);
  }
}

}  // namespace
}  // namespace rgmt::metrics_log
