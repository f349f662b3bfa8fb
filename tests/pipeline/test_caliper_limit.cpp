// The tree list's rules (tree_listing): the caliper limit, where the measured DBH decides and the
// segmentation radius stands in for a tree without one and, near the limit, must confirm it; and
// the sapling rule, a thin measured stem whose stack ends low.
#include <gtest/gtest.h>

#include <limits>

#include "rt/pipeline/mission.hpp"

namespace sylva {
namespace {

TreeResult reconstructed_with_dbh(double dbh_m, double stem_height_m = 12.0) {
  TreeResult r;
  r.reconstructed = true;
  r.traits.has_dbh = true;
  r.traits.dbh_m = dbh_m;
  r.traits.stem_height_m = stem_height_m;
  return r;
}

TEST(CaliperLimit, TheReconstructedDbhDecidesOverTheSegmentationRadius) {
  ReconstructionConfig config;
  config.min_listed_dbh_m = 0.08;
  TreeRecord sapling;
  sapling.mean_radius_m = 0.06;  // a thin stem's segmentation cylinder: 12 cm
  const TreeResult thin = reconstructed_with_dbh(0.055);
  EXPECT_FALSE(listed_in_tree_list(sapling, &thin, config, 1));
  const TreeResult thick = reconstructed_with_dbh(0.20);
  TreeRecord small_cylinder;
  small_cylinder.mean_radius_m = 0.03;
  EXPECT_TRUE(listed_in_tree_list(small_cylinder, &thick, config, 1));
}

TEST(CaliperLimit, NearTheLimitTheSegmentationCylindersMustReachItToo) {
  ReconstructionConfig config;
  ASSERT_TRUE(config.caliper_reads_cylinders);
  config.min_listed_dbh_m = 0.08;
  config.sapling_max_dbh_m = 0.20;
  // A sapling: 9 cm in the merged breast-height slice, 7 cm in its payloads' cylinders.
  TreeRecord sapling;
  sapling.mean_radius_m = 0.035;
  const TreeResult smeared = reconstructed_with_dbh(0.09);
  EXPECT_EQ(tree_listing(sapling, &smeared, config, 1), TreeListing::kCylindersBelowCaliper);
  // A pole at the limit reads the same in both: listed. Exactly at the limit passes.
  TreeRecord pole;
  pole.mean_radius_m = 0.045;
  EXPECT_EQ(tree_listing(pole, &smeared, config, 1), TreeListing::kListed);
  pole.mean_radius_m = 0.04;
  EXPECT_EQ(tree_listing(pole, &smeared, config, 1), TreeListing::kListed);
  // From sapling_max_dbh_m up the measured DBH decides alone (a thick stem's cylinder may miss).
  const TreeResult thick = reconstructed_with_dbh(0.20);
  EXPECT_EQ(tree_listing(sapling, &thick, config, 1), TreeListing::kListed);
  const TreeResult below = reconstructed_with_dbh(0.1999);
  EXPECT_EQ(tree_listing(sapling, &below, config, 1), TreeListing::kCylindersBelowCaliper);
  // Below the caliper the caliper is the reason; without a measured DBH the cylinders are the
  // estimate already (the caliper limit reads them).
  const TreeResult thin = reconstructed_with_dbh(0.05);
  EXPECT_EQ(tree_listing(sapling, &thin, config, 1), TreeListing::kBelowCaliper);
  EXPECT_EQ(tree_listing(sapling, nullptr, config, 1), TreeListing::kBelowCaliper);
  TreeResult no_dbh;
  no_dbh.reconstructed = true;
  no_dbh.traits.stem_height_m = 8.0;
  EXPECT_EQ(tree_listing(pole, &no_dbh, config, 1), TreeListing::kListed);
  // A NaN cylinder radius does not confirm anything.
  TreeRecord nan_radius;
  nan_radius.mean_radius_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(tree_listing(nan_radius, &smeared, config, 1), TreeListing::kCylindersBelowCaliper);
  // The rule comes before the sapling and payload rules: a short smeared sapling seen by one
  // payload of many is counted here.
  config.sapling_max_stem_height_m = 5.0;
  const TreeResult short_smeared = reconstructed_with_dbh(0.09, 3.3);
  sapling.payload_count = 1;
  EXPECT_EQ(tree_listing(sapling, &short_smeared, config, 19), TreeListing::kCylindersBelowCaliper);
  pole.payload_count = 1;
  EXPECT_EQ(tree_listing(pole, &short_smeared, config, 19), TreeListing::kSapling);
  config.sapling_max_stem_height_m = 0.0;
  EXPECT_EQ(tree_listing(pole, &short_smeared, config, 19), TreeListing::kTooFewPayloads);
  // Off: the reconstructed DBH alone decides, as before the rule; sapling_max_dbh_m = 0 too.
  config.caliper_reads_cylinders = false;
  EXPECT_EQ(tree_listing(sapling, &smeared, config, 1), TreeListing::kListed);
  config.caliper_reads_cylinders = true;
  config.sapling_max_dbh_m = 0.0;
  EXPECT_EQ(tree_listing(sapling, &smeared, config, 1), TreeListing::kListed);
}

TEST(CaliperLimit, WithoutAMeasuredDbhTheSegmentationRadiusStandsIn) {
  ReconstructionConfig config;
  config.min_listed_dbh_m = 0.08;
  TreeRecord tree;
  tree.mean_radius_m = 0.05;
  EXPECT_TRUE(listed_in_tree_list(tree, nullptr, config, 1));
  TreeResult no_dbh;
  no_dbh.reconstructed = true;        // a stack whose breast height was not reached
  no_dbh.traits.stem_height_m = 8.0;  // (tall enough for the sapling rule)
  EXPECT_TRUE(listed_in_tree_list(tree, &no_dbh, config, 1));
  TreeResult not_yet = reconstructed_with_dbh(0.02);
  not_yet.reconstructed = false;  // a stale result does not count
  EXPECT_TRUE(listed_in_tree_list(tree, &not_yet, config, 1));
  tree.mean_radius_m = 0.035;
  EXPECT_FALSE(listed_in_tree_list(tree, nullptr, config, 1));
}

TEST(SaplingRule, AThinStemEndingLowIsASapling) {
  ReconstructionConfig config;
  config.min_listed_dbh_m = 0.08;
  config.sapling_max_stem_height_m = 5.0;
  config.sapling_max_dbh_m = 0.20;
  TreeRecord tree;
  tree.mean_radius_m = 0.06;
  // A sapling smeared to 12 cm whose stem ends at its top, 3.3 m up.
  const TreeResult sapling = reconstructed_with_dbh(0.12, 3.3);
  EXPECT_EQ(tree_listing(tree, &sapling, config, 1), TreeListing::kSapling);
  EXPECT_FALSE(listed_in_tree_list(tree, &sapling, config, 1));
  // The same width tracked to 9 m is a tree; a 30 cm stub ending at 3.3 m too.
  const TreeResult tall = reconstructed_with_dbh(0.12, 9.0);
  EXPECT_EQ(tree_listing(tree, &tall, config, 1), TreeListing::kListed);
  const TreeResult stub = reconstructed_with_dbh(0.30, 3.3);
  EXPECT_EQ(tree_listing(tree, &stub, config, 1), TreeListing::kListed);
  // Below the caliper the caliper is the reason.
  const TreeResult thin = reconstructed_with_dbh(0.05, 3.3);
  EXPECT_EQ(tree_listing(tree, &thin, config, 1), TreeListing::kBelowCaliper);
  // A stack that missed breast height: the segmentation radius is the DBH estimate (12 cm), the
  // stack's height still counts.
  TreeResult no_dbh;
  no_dbh.reconstructed = true;
  no_dbh.traits.stem_height_m = 2.3;
  EXPECT_EQ(tree_listing(tree, &no_dbh, config, 1), TreeListing::kSapling);
  no_dbh.traits.stem_height_m = 7.0;
  EXPECT_EQ(tree_listing(tree, &no_dbh, config, 1), TreeListing::kListed);
  // Not reconstructed (no stack, or a stale one): no stem height to read, the tree stays listed.
  EXPECT_EQ(tree_listing(tree, nullptr, config, 1), TreeListing::kListed);
  TreeResult stale = reconstructed_with_dbh(0.12, 3.3);
  stale.reconstructed = false;
  EXPECT_EQ(tree_listing(tree, &stale, config, 1), TreeListing::kListed);
  // Both thresholds are strict: 20 cm exactly, or a stack ending at 5 m exactly, is a tree.
  const TreeResult at_dbh = reconstructed_with_dbh(0.20, 3.3);
  EXPECT_EQ(tree_listing(tree, &at_dbh, config, 1), TreeListing::kListed);
  const TreeResult at_height = reconstructed_with_dbh(0.12, 5.0);
  EXPECT_EQ(tree_listing(tree, &at_height, config, 1), TreeListing::kListed);
  // A NaN DBH estimate is not listed (as before the sapling rule); a NaN stem height is no
  // sapling.
  TreeRecord nan_radius;
  nan_radius.mean_radius_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(tree_listing(nan_radius, nullptr, config, 1), TreeListing::kBelowCaliper);
  config.min_listed_dbh_m = 0.0;
  EXPECT_EQ(tree_listing(nan_radius, nullptr, config, 1), TreeListing::kBelowCaliper);
  config.min_listed_dbh_m = 0.08;
  const TreeResult nan_height =
      reconstructed_with_dbh(0.12, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(tree_listing(tree, &nan_height, config, 1), TreeListing::kListed);
  // Either threshold at 0 disables the rule.
  config.sapling_max_stem_height_m = 0.0;
  EXPECT_EQ(tree_listing(tree, &sapling, config, 1), TreeListing::kListed);
  config.sapling_max_stem_height_m = 5.0;
  config.sapling_max_dbh_m = 0.0;
  EXPECT_EQ(tree_listing(tree, &sapling, config, 1), TreeListing::kListed);
}

TEST(PayloadRule, ATreeSeenByOnePayloadOfManyIsNotListed) {
  ReconstructionConfig config;
  ASSERT_EQ(config.min_listed_payloads, 2);
  const TreeResult stem = reconstructed_with_dbh(0.30);
  TreeRecord once;
  once.mean_radius_m = 0.15;
  once.payload_count = 1;
  EXPECT_EQ(tree_listing(once, &stem, config, 19), TreeListing::kTooFewPayloads);
  EXPECT_EQ(tree_listing(once, nullptr, config, 2), TreeListing::kTooFewPayloads);
  // A single-payload mission (a static scan) cannot see a tree twice: every tree is listed.
  EXPECT_EQ(tree_listing(once, &stem, config, 1), TreeListing::kListed);
  TreeRecord twice = once;
  twice.payload_count = 2;
  EXPECT_EQ(tree_listing(twice, &stem, config, 19), TreeListing::kListed);
  // The caliper limit is read first.
  const TreeResult thin = reconstructed_with_dbh(0.05);
  EXPECT_EQ(tree_listing(once, &thin, config, 19), TreeListing::kBelowCaliper);
  // 1: every tree (the paper); more payloads are asked of every tree in a longer mission.
  config.min_listed_payloads = 1;
  EXPECT_EQ(tree_listing(once, &stem, config, 19), TreeListing::kListed);
  config.min_listed_payloads = 3;
  EXPECT_EQ(tree_listing(twice, &stem, config, 19), TreeListing::kTooFewPayloads);
  EXPECT_EQ(tree_listing(twice, &stem, config, 2), TreeListing::kListed);
}

}  // namespace
}  // namespace sylva
