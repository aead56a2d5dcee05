#include "nirtrack/common/result.h"

#include <gtest/gtest.h>

namespace nirtrack {
namespace {

Result<int> parse_positive(int v) {
    if (v <= 0) return Result<int>::error(std::to_string(v) + " is not positive");
    return v;
}

TEST(Status, ContextIsPrependedToErrorsOnly) {
    EXPECT_TRUE(Status::ok().with_context("x"));
    const Status e = Status::error("bad value").with_context("config.yaml");
    ASSERT_FALSE(e);
    EXPECT_EQ(e.message(), "config.yaml: bad value");
}

TEST(Result, CarriesValueOrError) {
    auto good = parse_positive(3);
    ASSERT_TRUE(good);
    EXPECT_EQ(*good, 3);
    auto bad = parse_positive(-1);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.message(), "-1 is not positive");
}

}  // namespace
}  // namespace nirtrack
