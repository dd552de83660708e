// The features contract's labels and units, read from the embedded data-schema/features-v1.json: every column the
// features library writes has a label of its own, and a column the contract does not know names itself.
#include "eti/schema/features_spec.hpp"

#include <gtest/gtest.h>

namespace {
TEST(FeaturesLabels, ColumnsHaveTheirLabelsAndUnits) {
  EXPECT_EQ(eti::schema::feature_label("trial_time_s"), "a trial time");
  EXPECT_EQ(eti::schema::feature_unit("trial_time_s"), "s");
  EXPECT_EQ(eti::schema::feature_label("glottic_open_max_pct"), "the best glottic opening");
  EXPECT_EQ(eti::schema::feature_unit("glottic_open_max_pct"), "%");
  EXPECT_EQ(eti::schema::feature_unit("attempts"), "1");
}

TEST(FeaturesLabels, AnUndeclaredColumnIsItsOwnLabelWithNoUnit) {
  EXPECT_EQ(eti::schema::feature_label("my_extra_feature"), "my_extra_feature");
  EXPECT_EQ(eti::schema::feature_unit("my_extra_feature"), "");
}
}  // namespace
