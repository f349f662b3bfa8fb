// The strict configuration loader: every error names file, line and key; defaults are the paper's.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "rt/pipeline/config_loader.hpp"

namespace sylva {
namespace {

const std::string kDefaultFile = std::string(SYLVA_SOURCE_DIR) + "/config/sylva.toml";

Error load_error(const std::string& text) {
  auto r = load_config_text(text, "test.toml");
  EXPECT_FALSE(r.ok()) << "expected an error for:\n" << text;
  return r.ok() ? Error{} : r.error();
}

TEST(Config, ShippedFileHasEveryKeyAndTheCodeDefaults) {
  auto loaded = load_config(kDefaultFile, LoadOptions{.require_every_key = true});
  ASSERT_TRUE(loaded) << loaded.error().describe();
  EXPECT_EQ(format_config(*loaded), format_config(SylvaConfig{}));
}

TEST(Config, PaperValuesAreTheDefaults) {
  const SylvaConfig c;
  EXPECT_DOUBLE_EQ(c.method.payload.voxel_size_m, 0.01);
  EXPECT_DOUBLE_EQ(c.method.payload.path_length_m, 20.0);
  EXPECT_DOUBLE_EQ(c.method.payload.range_crop_m, 20.0);
  EXPECT_EQ(c.method.rht.iterations, 500);
  EXPECT_DOUBLE_EQ(c.method.reconstruction.coverage_distance_m, 10.0);
  EXPECT_NEAR(c.method.reconstruction.coverage_angle_rad, 3.14159265, 1e-8);
  EXPECT_DOUBLE_EQ(c.method.reconstruction.dbh_height_m, 1.3);
  EXPECT_DOUBLE_EQ(c.runtime.scheduler.payload_deadline_s, 19.8);
}

TEST(Config, FormattedConfigLoadsBackToTheSameValues) {
  SylvaConfig c;
  c.method.payload.voxel_size_m = 0.05;
  c.method.segmentation.band_low_m = {0.4, 1.9, 3.9};
  c.method.reconstruction.fitter = CircleFitterKind::kHough;
  c.drivers.output.crs = "EPSG:2056";
  const std::string text = format_config(c);
  auto back = load_config_text(text, "roundtrip.toml");
  ASSERT_TRUE(back) << back.error().describe();
  EXPECT_EQ(format_config(*back), format_config(c));
}

TEST(Config, UnknownKeyNamesFileLineAndKeyAndSuggests) {
  const Error e = load_error("config_version = 1\n[payload]\nvoxel_size = 0.01\n");
  EXPECT_EQ(e.code, ErrorCode::kConfig);
  EXPECT_NE(e.message.find("test.toml:3: key 'payload.voxel_size': unknown key"), std::string::npos)
      << e.message;
  EXPECT_NE(e.message.find("did you mean 'payload.voxel_size_m'"), std::string::npos) << e.message;
}

TEST(Config, UnknownTableIsAnError) {
  const Error e = load_error("config_version = 1\n[payloads]\nvoxel_size_m = 0.01\n");
  EXPECT_NE(e.message.find("test.toml:2: table 'payloads': unknown table"), std::string::npos)
      << e.message;
}

TEST(Config, WrongTypeSaysWhatWasExpectedAndFound) {
  const Error e = load_error("config_version = 1\n\n[rht]\niterations = \"many\"\n");
  EXPECT_NE(
      e.message.find("test.toml:4: key 'rht.iterations': expected an integer in [1, 1000000], "
                     "found the string \"many\""),
      std::string::npos)
      << e.message;
}

TEST(Config, OutOfRangeValue) {
  const Error e = load_error("config_version = 1\n[payload]\nvoxel_size_m = -0.01\n");
  EXPECT_NE(
      e.message.find("test.toml:3: key 'payload.voxel_size_m': expected a number in [0.001, 1.0], "
                     "found the number -0.01"),
      std::string::npos)
      << e.message;
}

TEST(Config, IntegerWhereRealExpectedIsAccepted) {
  auto r = load_config_text("config_version = 1\n[payload]\npath_length_m = 25\n", "t.toml");
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_DOUBLE_EQ(r->method.payload.path_length_m, 25.0);
}

TEST(Config, RealWhereIntegerExpectedIsRejected) {
  const Error e = load_error("config_version = 1\n[rht]\niterations = 500.5\n");
  EXPECT_NE(e.message.find("found the number 500.5"), std::string::npos) << e.message;
}

TEST(Config, MissingRequiredKey) {
  const Error e = load_error("[payload]\nvoxel_size_m = 0.01\n");
  EXPECT_NE(e.message.find("key 'config_version': required key is missing"), std::string::npos)
      << e.message;
}

TEST(Config, CompletenessModeReportsTheFirstMissingKey) {
  auto r = load_config_text("config_version = 1\n", "partial.toml",
                            LoadOptions{.require_every_key = true});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("key 'payload.cut': required key is missing"), std::string::npos)
      << r.error().message;
}

TEST(Config, BadEnumListsTheChoices) {
  const Error e = load_error("config_version = 1\n[reconstruction]\nfitter = \"lsq\"\n");
  EXPECT_NE(e.message.find("expected one of \"rht\", \"ransac_density\", \"ransac\", \"hough\""),
            std::string::npos)
      << e.message;
}

TEST(Config, ArrayOfWrongLengthAndBadElement) {
  EXPECT_NE(load_error("config_version = 1\n[segmentation]\nband_low_m = [0.5, 2.0]\n")
                .message.find("expected an array of 3 numbers"),
            std::string::npos);
  EXPECT_NE(load_error("config_version = 1\n[segmentation]\nband_low_m = [0.5, \"x\", 4.0]\n")
                .message.find("key 'segmentation.band_low_m[1]'"),
            std::string::npos);
}

TEST(Config, CrossFieldRelations) {
  EXPECT_NE(load_error("config_version = 1\n[segmentation]\nband_low_m = [0.5, 3.5, 4.0]\n")
                .message.find("segmentation.band_low_m[1]': expected below band_high_m[1]"),
            std::string::npos);
  EXPECT_NE(
      load_error("config_version = 1\n[output]\ncrs = \"WGS84\"\n").message.find("output.crs"),
      std::string::npos);
}

TEST(Config, InvalidTomlNamesTheLine) {
  const Error e = load_error("config_version = 1\n[payload\n");
  EXPECT_NE(e.message.find("test.toml:2: not valid TOML"), std::string::npos) << e.message;
}

TEST(Config, WrongVersion) {
  const Error e = load_error("config_version = 2\n");
  EXPECT_NE(e.message.find("key 'config_version': expected an integer in [1, 1]"),
            std::string::npos)
      << e.message;
}

TEST(Config, MissingFileIsAnIoError) {
  auto r = load_config("/nonexistent/sylva.toml");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_NE(r.error().message.find("/nonexistent/sylva.toml"), std::string::npos);
}

TEST(Config, ThreadTables) {
  auto r =
      load_config_text("config_version = 1\n[threads.ingest]\npriority = 90\ncpu = 1\n", "t.toml");
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_EQ(r->runtime.threads.ingest.priority, 90);
  EXPECT_EQ(r->runtime.threads.ingest.cpu, 1);
  EXPECT_NE(load_error("config_version = 1\n[threads.ingest]\nnice = 1\n")
                .message.find("threads.ingest.nice"),
            std::string::npos);
}

}  // namespace
}  // namespace sylva

namespace sylva {
namespace {

TEST(Config, CanSignalSpecIsCheckedWithItsKey) {
  const Error e = load_error("config_version = 1\n[can]\nbattery_v = \"0x101 6 4 le u 0.01\"\n");
  EXPECT_NE(e.message.find("key 'can.battery_v'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("byte length"), std::string::npos) << e.message;
}

}  // namespace
}  // namespace sylva
