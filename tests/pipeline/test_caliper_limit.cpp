// The tree list's caliper limit (listed_in_tree_list): the measured DBH decides; the segmentation
// radius only stands in for a tree without one.
#include <gtest/gtest.h>

#include "rt/pipeline/mission.hpp"

namespace sylva {
namespace {

TreeResult reconstructed_with_dbh(double dbh_m) {
  TreeResult r;
  r.reconstructed = true;
  r.traits.has_dbh = true;
  r.traits.dbh_m = dbh_m;
  return r;
}

TEST(CaliperLimit, TheReconstructedDbhDecidesOverTheSegmentationRadius) {
  ReconstructionConfig config;
  config.min_listed_dbh_m = 0.08;
  TreeRecord sapling;
  sapling.mean_radius_m = 0.06;  // a thin stem's segmentation cylinder: 12 cm
  const TreeResult thin = reconstructed_with_dbh(0.055);
  EXPECT_FALSE(listed_in_tree_list(sapling, &thin, config));
  const TreeResult thick = reconstructed_with_dbh(0.20);
  TreeRecord small_cylinder;
  small_cylinder.mean_radius_m = 0.03;
  EXPECT_TRUE(listed_in_tree_list(small_cylinder, &thick, config));
}

TEST(CaliperLimit, WithoutAMeasuredDbhTheSegmentationRadiusStandsIn) {
  ReconstructionConfig config;
  config.min_listed_dbh_m = 0.08;
  TreeRecord tree;
  tree.mean_radius_m = 0.05;
  EXPECT_TRUE(listed_in_tree_list(tree, nullptr, config));
  TreeResult no_dbh;
  no_dbh.reconstructed = true;  // a stack whose breast height was not reached
  EXPECT_TRUE(listed_in_tree_list(tree, &no_dbh, config));
  TreeResult not_yet = reconstructed_with_dbh(0.02);
  not_yet.reconstructed = false;  // a stale result does not count
  EXPECT_TRUE(listed_in_tree_list(tree, &not_yet, config));
  tree.mean_radius_m = 0.035;
  EXPECT_FALSE(listed_in_tree_list(tree, nullptr, config));
}

}  // namespace
}  // namespace sylva
