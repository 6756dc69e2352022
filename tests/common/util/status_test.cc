#include "common/util/status.h"

#include <gtest/gtest.h>

namespace rgmt {
namespace {

StatusOr<int> Half(int x) {
  if (x % 2 != 0) return InvalidArgumentError("x (" + std::to_string(x) + ") must be even");
  return x / 2;
}

Status Quarter(int x, int* out) {
  RGMT_ASSIGN_OR_RETURN(int h, Half(x));
  RGMT_ASSIGN_OR_RETURN(*out, Half(h));
  return OkStatus();
}

TEST(StatusTest, OkAndError) {
  EXPECT_TRUE(OkStatus().ok());
  const Status s = NotFoundError("a.csv: no such file");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.ToString(), "not found: a.csv: no such file");
  EXPECT_EQ(s.WithPrefix("import").message(), "import: a.csv: no such file");
}

TEST(StatusTest, StatusOrPropagates) {
  int out = 0;
  EXPECT_TRUE(Quarter(8, &out).ok());
  EXPECT_EQ(out, 2);
  const Status s = Quarter(6, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "x (3) must be even");
}

TEST(StatusDeathTest, CheckAbortsNamingFunctionAndValue) {
  EXPECT_DEATH({ RGMT_CHECK(1 + 1 == 3) << "value " << 2; },
               "CHECK failed in .*1 \\+ 1 == 3: value 2");
}

TEST(StatusDeathTest, ValueOfErrorAborts) {
  StatusOr<int> v = InvalidArgumentError("bad");
  EXPECT_DEATH({ (void)v.value(); }, "bad");
}

}  // namespace
}  // namespace rgmt
