#include "common/core/status.h"

#include <gtest/gtest.h>

namespace hair {
namespace {

Result<int> Half(int x) {
  if (x % 2) return InvalidArgument("odd number " + std::to_string(x) + ", expected an even one");
  return x / 2;
}

Result<int> Quarter(int x) {
  HAIR_ASSIGN_OR_RETURN(int h, Half(x));
  return Half(h);
}

TEST(Status, CarriesCodeAndMessage) {
  Status s = NotFound("station 3 is missing");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.ToString(), "NotFound: station 3 is missing");
  EXPECT_EQ(s.WithContext("session x").message(), "session x: station 3 is missing");
  EXPECT_TRUE(Status::Ok().ok());
}

TEST(Result, PropagatesErrors) {
  EXPECT_EQ(*Quarter(8), 2);
  Result<int> r = Quarter(6);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "odd number 3, expected an even one");
}

}  // namespace
}  // namespace hair
