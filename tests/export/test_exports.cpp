// The marteloscope writers: trees.csv, the PLY meshes, trees.las (read back by this test's own
// minimal LAS 1.4 reader, not drivers/io), marteloscope.gpkg and dtm.tif (read back through GDAL,
// and by ogrinfo / gdalinfo when they are installed).
#include <gdal.h>
#include <gtest/gtest.h>
#include <ogr_api.h>
#include <ogr_srs_api.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "drivers/export/atomic_file.hpp"
#include "drivers/export/exporters.hpp"
#include "drivers/export/gdal_export.hpp"
#include "drivers/io/las.hpp"
#include "tests/export/export_fixture.hpp"

namespace sylva::exports {
namespace {

using test::sample_marteloscope;
using test::ScratchDir;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string run(const std::string& command) {
  std::string out;
  if (FILE* p = ::popen((command + " 2>&1").c_str(), "r")) {
    char buffer[4096];
    std::size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof buffer, p)) > 0) out.append(buffer, n);
    ::pclose(p);
  }
  return out;
}

bool have_tool(const char* name) {
  return std::filesystem::exists(std::string("/usr/bin/") + name);
}

template <typename T>
T get(const std::string& bytes, std::size_t at) {
  T v{};
  EXPECT_LE(at + sizeof(T), bytes.size());
  if (at + sizeof(T) <= bytes.size()) std::memcpy(&v, bytes.data() + at, sizeof(T));
  return v;
}

TEST(AtomicFile, ReplacesWholeAndLeavesNoTemporary) {
  const ScratchDir scratch("atomic");
  const std::string& dir = scratch.path();
  const std::string path = dir + "/a.txt";
  ASSERT_TRUE(write_file_atomically(path, std::string_view("first")));
  ASSERT_TRUE(write_file_atomically(path, std::string_view("second")));
  EXPECT_EQ(slurp(path), "second");
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1u);
  const auto bad = write_file_atomically(dir + "/no/such/dir/x.txt", std::string_view("x"));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("no/such/dir"), std::string::npos);
}

TEST(AtomicFile, AWriterNeverCommittedLeavesTheOldFileAndNoTemporary) {
  const ScratchDir scratch("atomic-writer");
  const std::string path = scratch.path() + "/a.bin";
  ASSERT_TRUE(write_file_atomically(path, std::string_view("old")));
  {
    AtomicFileWriter writer;
    ASSERT_TRUE(writer.open(path));
    ASSERT_TRUE(writer.write(std::as_bytes(std::span("partial", 7))));
    EXPECT_TRUE(std::filesystem::exists(temporary_path_for(path)));
  }  // destroyed without commit()
  EXPECT_EQ(slurp(path), "old");
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(path)));
  AtomicFileWriter closed;
  EXPECT_FALSE(closed.write(std::as_bytes(std::span("x", 1))));  // never opened
  EXPECT_FALSE(closed.commit());
}

TEST(AtomicFile, AFailedRenameSaysSoAndLeavesNoTemporary) {
  // The target is a non-empty directory: rename() over it fails after every byte was written.
  const ScratchDir scratch("atomic-rename");
  const std::string path = scratch.path() + "/taken";
  std::filesystem::create_directories(path + "/inside");
  AtomicFileWriter writer;
  ASSERT_TRUE(writer.open(path));
  ASSERT_TRUE(writer.write(std::as_bytes(std::span("data", 4))));
  const Status s = writer.commit();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("rename"), std::string::npos) << s.error().message;
  EXPECT_TRUE(std::filesystem::is_directory(path + "/inside"));
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(path)));
}

TEST(TreesCsv, HasEveryTreeSpeciesAndPlotCoordinates) {
  const ScratchDir scratch("csv");
  const std::string& dir = scratch.path();
  const Marteloscope m = sample_marteloscope("EPSG:32633", {500000.0, 5000000.0, 100.0});
  ASSERT_TRUE(write_trees_csv(dir + "/trees.csv", m));
  std::istringstream in(slurp(dir + "/trees.csv"));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, kTreesCsvHeader);
  std::vector<std::string> rows;
  while (std::getline(in, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 3u);
  // Tree 3: x = 6 (plot) + 500000 (origin); species empty; plot_x_m = 6.
  EXPECT_EQ(rows[0].rfind("3,500006.0000,5000004.0000,100.5000,0.2300,23.00,", 0), 0u) << rows[0];
  EXPECT_NE(rows[0].find(",0.900,,6.0000,4.0000"), std::string::npos) << rows[0];
  // Tree 11 is not reconstructed: its traits are empty, not zero.
  EXPECT_EQ(rows[2].rfind("11,500022.0000,5000012.0000,100.5000,,,,,,,,201.0,11,0,,,22.0000,", 0),
            0u)
      << rows[2];
}

TEST(MeshPly, HeaderCountsMatchParts) {
  const ScratchDir scratch("ply");
  const std::string& dir = scratch.path();
  const Marteloscope m = sample_marteloscope();
  ASSERT_TRUE(write_mesh_ply(dir + "/stems.ply", m.stem_meshes, m.origin_m));
  const std::string bytes = slurp(dir + "/stems.ply");
  EXPECT_NE(bytes.find("element vertex 8\n"), std::string::npos);
  EXPECT_NE(bytes.find("element face 8\n"), std::string::npos);
  EXPECT_NE(bytes.find("property int tree_id\n"), std::string::npos);
  const std::size_t body = bytes.find("end_header\n") + 11;
  EXPECT_EQ(bytes.size(), body + 8 * 24 + 8 * (1 + 12 + 4));
  // The last face belongs to tree 7 and references its vertices (4..7).
  const std::size_t last = bytes.size() - 17;
  EXPECT_EQ(get<std::uint8_t>(bytes, last), 3);
  EXPECT_EQ(get<std::uint32_t>(bytes, last + 1), 6u);
  EXPECT_EQ(get<std::int32_t>(bytes, last + 13), 7);
  // Terrain: 6 x 5 nodes, one unknown: 29 vertices; 20 cells minus the one at (0, 0).
  const MeshPart t = terrain_mesh(m.terrain);
  EXPECT_EQ(t.vertices.size(), 29u);
  EXPECT_EQ(t.faces.size(), 2u * 19u);
}

// An independent minimal LAS 1.4 reader: public header, the extra-bytes VLR, format 6 records.
struct MiniLas {
  std::uint8_t major = 0, minor = 0, format = 0;
  std::uint16_t record_length = 0;
  std::uint64_t count = 0;
  std::string extra_name;
  std::uint8_t extra_type = 0;
  std::vector<std::array<double, 3>> xyz;
  std::vector<std::uint32_t> tree_id;
};

MiniLas read_mini_las(const std::string& bytes) {
  MiniLas l;
  EXPECT_EQ(bytes.substr(0, 4), "LASF");
  l.major = get<std::uint8_t>(bytes, 24);
  l.minor = get<std::uint8_t>(bytes, 25);
  const auto header_size = get<std::uint16_t>(bytes, 94);
  const auto point_offset = get<std::uint32_t>(bytes, 96);
  const auto vlrs = get<std::uint32_t>(bytes, 100);
  l.format = get<std::uint8_t>(bytes, 104);
  l.record_length = get<std::uint16_t>(bytes, 105);
  double scale[3], offset[3];
  for (int a = 0; a < 3; ++a) {
    scale[a] = get<double>(bytes, 131 + 8 * static_cast<std::size_t>(a));
    offset[a] = get<double>(bytes, 155 + 8 * static_cast<std::size_t>(a));
  }
  l.count = get<std::uint64_t>(bytes, 247);
  std::size_t at = header_size;
  std::size_t id_offset = 0;
  bool found = false;
  for (std::uint32_t v = 0; v < vlrs; ++v) {
    const std::string user(bytes.data() + at + 2, strnlen(bytes.data() + at + 2, 16));
    const auto record = get<std::uint16_t>(bytes, at + 18);
    const auto length = get<std::uint16_t>(bytes, at + 20);
    if (user == "LASF_Spec" && record == 4) {
      // Descriptors of 192 bytes: data_type at 2, name at 4 (32 chars); fields follow the
      // format's 30 bytes in order.
      std::size_t field_offset = 30;
      for (std::size_t d = 0; d + 192 <= length; d += 192) {
        const std::size_t base = at + 54 + d;
        const std::string name(bytes.data() + base + 4, strnlen(bytes.data() + base + 4, 32));
        const auto type = get<std::uint8_t>(bytes, base + 2);
        if (name == "tree_id") {
          l.extra_name = name;
          l.extra_type = type;
          id_offset = field_offset;
          found = true;
        }
        field_offset += type == 5 ? 4 : 0;
      }
    }
    at += 54 + length;
  }
  EXPECT_TRUE(found);
  for (std::uint64_t i = 0; i < l.count; ++i) {
    const std::size_t r = point_offset + i * l.record_length;
    std::array<double, 3> p{};
    for (int a = 0; a < 3; ++a) {
      p[static_cast<std::size_t>(a)] =
          get<std::int32_t>(bytes, r + 4 * static_cast<std::size_t>(a)) * scale[a] + offset[a];
    }
    l.xyz.push_back(p);
    if (found) l.tree_id.push_back(get<std::uint32_t>(bytes, r + id_offset));
  }
  return l;
}

TEST(TreesLas, IndependentReaderGetsPointsAndTreeIds) {
  const ScratchDir scratch("las");
  const std::string& dir = scratch.path();
  const Marteloscope m = sample_marteloscope("local", {650000.0, 5800000.0, 300.0});
  ASSERT_TRUE(write_trees_las(dir + "/trees.las", m));
  const MiniLas l = read_mini_las(slurp(dir + "/trees.las"));
  EXPECT_EQ(l.major, 1);
  EXPECT_EQ(l.minor, 4);
  EXPECT_EQ(l.format, 6);
  EXPECT_EQ(l.record_length, 34);
  EXPECT_EQ(l.extra_name, "tree_id");
  EXPECT_EQ(l.extra_type, 5);  // uint32
  ASSERT_EQ(l.count, m.points.size());
  ASSERT_EQ(l.tree_id.size(), m.points.size());
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    EXPECT_EQ(l.tree_id[i], m.point_tree_ids[i]);
    EXPECT_NEAR(l.xyz[i][0], m.points[i].x_m + 650000.0, 0.0011);
    EXPECT_NEAR(l.xyz[i][1], m.points[i].y_m + 5800000.0, 0.0011);
    EXPECT_NEAR(l.xyz[i][2], m.points[i].z_m + 300.0, 0.0011);
  }
}

class TreesLasChunks : public ::testing::TestWithParam<std::size_t> {};

TEST_P(TreesLasChunks, StreamedInChunksGivesTheInMemoryEncodersBytes) {
  // No points, exactly two chunks, and more than two with a partial last one: the streamed file
  // must be encode_las's bytes.
  const ScratchDir scratch("las-chunks");
  Marteloscope m = sample_marteloscope("local", {650000.0, 5800000.0, 300.0});
  const std::size_t n = GetParam();
  m.points.resize(n);
  m.point_tree_ids.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.points[i] = {static_cast<float>(i % 997) * 0.01f, static_cast<float>(i % 991) * -0.02f,
                   static_cast<float>(i % 13) * 0.5f};
    m.point_tree_ids[i] = static_cast<std::uint32_t>(1 + i % 40);
  }
  const std::string path = scratch.path() + "/trees.las";
  ASSERT_TRUE(write_trees_las(path, m));
  io::CloudData cloud;
  cloud.offset_m = m.origin_m;
  cloud.points = m.points;
  auto expected = io::encode_las(cloud, std::span<const std::uint32_t>(m.point_tree_ids), path);
  ASSERT_TRUE(expected);
  const std::string written = slurp(path);
  ASSERT_EQ(written.size(), expected->size());
  EXPECT_EQ(std::memcmp(written.data(), expected->data(), written.size()), 0);
  EXPECT_EQ(read_mini_las(written).count, n);
}
INSTANTIATE_TEST_SUITE_P(Sizes, TreesLasChunks,
                         ::testing::Values(std::size_t{0}, 2 * kLasChunkPoints,
                                           2 * kLasChunkPoints + 1234));

TEST(TreesLas, AnUnstorablePointLeavesTheOldFileAndNoTemporary) {
  const ScratchDir scratch("las-bad");
  const std::string path = scratch.path() + "/trees.las";
  Marteloscope m = sample_marteloscope("local", {0.0, 0.0, 0.0});
  ASSERT_TRUE(write_trees_las(path, m));
  const std::string before = slurp(path);
  m.points[m.points.size() / 2].y_m = std::numeric_limits<float>::quiet_NaN();
  const Status s = write_trees_las(path, m);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("trees.las: point"), std::string::npos) << s.error().message;
  EXPECT_EQ(slurp(path), before);
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(path)));
}

struct GdalDataset {
  explicit GdalDataset(const std::string& path, unsigned flags) {
    GDALAllRegister();
    ds = GDALOpenEx(path.c_str(), flags | GDAL_OF_READONLY, nullptr, nullptr, nullptr);
  }
  ~GdalDataset() {
    if (ds != nullptr) GDALClose(ds);
  }
  GdalDataset(const GdalDataset&) = delete;
  GdalDataset& operator=(const GdalDataset&) = delete;
  GDALDatasetH ds = nullptr;
};

TEST(GeoPackage, LayersCountsAttributesAndCrs) {
  const ScratchDir scratch("gpkg");
  const std::string& dir = scratch.path();
  const Marteloscope m = sample_marteloscope("EPSG:32633", {500000.0, 5000000.0, 100.0});
  const std::string path = dir + "/marteloscope.gpkg";
  ASSERT_TRUE(write_geopackage(path, m));
  {
    GdalDataset g(path, GDAL_OF_VECTOR);
    ASSERT_NE(g.ds, nullptr);
    std::map<std::string, long long> counts;
    for (int i = 0; i < GDALDatasetGetLayerCount(g.ds); ++i) {
      OGRLayerH layer = GDALDatasetGetLayer(g.ds, i);
      counts[OGR_L_GetName(layer)] = OGR_L_GetFeatureCount(layer, TRUE);
    }
    EXPECT_EQ(counts["trees"], 3);
    EXPECT_EQ(counts["crowns"], 2);
    EXPECT_EQ(counts["stems"], 2);
    EXPECT_EQ(counts["trajectory"], 1);
    EXPECT_EQ(counts["plot"], 1);
    OGRLayerH trees = GDALDatasetGetLayerByName(g.ds, "trees");
    ASSERT_NE(trees, nullptr);
    OGRSpatialReferenceH srs = OGR_L_GetSpatialRef(trees);
    ASSERT_NE(srs, nullptr);
    EXPECT_STREQ(OSRGetAuthorityCode(srs, nullptr), "32633");
    OGR_L_ResetReading(trees);
    int seen = 0;
    while (OGRFeatureH f = OGR_L_GetNextFeature(trees)) {
      const auto id = OGR_F_GetFieldAsInteger(f, OGR_F_GetFieldIndex(f, "tree_id"));
      const int dbh = OGR_F_GetFieldIndex(f, "dbh_m");
      OGRGeometryH geom = OGR_F_GetGeometryRef(f);
      EXPECT_NEAR(OGR_G_GetX(geom, 0), 500000.0 + 2.0 * id, 1e-6);
      EXPECT_NEAR(OGR_G_GetZ(geom, 0), 100.5, 1e-6);
      if (id == 11) {
        EXPECT_FALSE(OGR_F_IsFieldSetAndNotNull(f, dbh));  // not reconstructed: null, not 0
      } else {
        EXPECT_NEAR(OGR_F_GetFieldAsDouble(f, dbh), 0.01 * id + 0.2, 1e-9);
      }
      ++seen;
      OGR_F_Destroy(f);
    }
    EXPECT_EQ(seen, 3);
    OGRLayerH stems = GDALDatasetGetLayerByName(g.ds, "stems");
    OGR_L_ResetReading(stems);
    OGRFeatureH f = OGR_L_GetNextFeature(stems);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(OGR_G_GetPointCount(OGR_F_GetGeometryRef(f)), 5);
    EXPECT_TRUE(OGR_G_Is3D(OGR_F_GetGeometryRef(f)));
    OGR_F_Destroy(f);
  }
  if (!have_tool("ogrinfo"))
    GTEST_SKIP() << "ogrinfo not installed (gdal-bin): GDAL read-back only";
  const std::string info = run("ogrinfo -al -so " + path);
  EXPECT_NE(info.find("Layer name: trees"), std::string::npos) << info;
  EXPECT_NE(info.find("Layer name: plot"), std::string::npos) << info;
  EXPECT_NE(info.find("Feature Count: 3"), std::string::npos) << info;
  EXPECT_EQ(info.find("ERROR"), std::string::npos) << info;
}

TEST(GeoPackage, LocalFrameHasNoCrsAndUnknownCrsFails) {
  const ScratchDir scratch("gpkg_local");
  const std::string& dir = scratch.path();
  ASSERT_TRUE(write_geopackage(dir + "/m.gpkg", sample_marteloscope("local")));
  {
    GdalDataset g(dir + "/m.gpkg", GDAL_OF_VECTOR);
    ASSERT_NE(g.ds, nullptr);
    // A local engineering frame in metres, never "undefined geographic" (degrees).
    OGRSpatialReferenceH srs = OGR_L_GetSpatialRef(GDALDatasetGetLayerByName(g.ds, "trees"));
    ASSERT_NE(srs, nullptr);
    EXPECT_TRUE(OSRIsLocal(srs));
    EXPECT_FALSE(OSRIsGeographic(srs));
  }
  const auto bad = write_geopackage(dir + "/bad.gpkg", sample_marteloscope("EPSG:99999999"));
  EXPECT_FALSE(bad);
  EXPECT_FALSE(std::filesystem::exists(dir + "/bad.gpkg"));
}

TEST(DtmGeotiff, GeotransformNodataAndValues) {
  const ScratchDir scratch("tif");
  const std::string& dir = scratch.path();
  const Marteloscope m = sample_marteloscope("EPSG:32633", {500000.0, 5000000.0, 100.0});
  const std::string path = dir + "/dtm.tif";
  ASSERT_TRUE(write_dtm_geotiff(path, m));
  {
    GdalDataset g(path, GDAL_OF_RASTER);
    ASSERT_NE(g.ds, nullptr);
    EXPECT_EQ(GDALGetRasterXSize(g.ds), 6);
    EXPECT_EQ(GDALGetRasterYSize(g.ds), 5);
    double t[6];
    ASSERT_EQ(GDALGetGeoTransform(g.ds, t), CE_None);
    EXPECT_DOUBLE_EQ(t[0], 500000.0 - 2.0 - 0.25);
    EXPECT_DOUBLE_EQ(t[3], 5000000.0 - 1.0 + 4 * 0.5 + 0.25);
    EXPECT_DOUBLE_EQ(t[1], 0.5);
    EXPECT_DOUBLE_EQ(t[5], -0.5);
    GDALRasterBandH band = GDALGetRasterBand(g.ds, 1);
    EXPECT_EQ(GDALGetRasterDataType(band), GDT_Float32);
    int has_nodata = 0;
    EXPECT_FLOAT_EQ(static_cast<float>(GDALGetRasterNoDataValue(band, &has_nodata)), kDtmNodata);
    EXPECT_TRUE(has_nodata);
    std::vector<float> px(30);
    ASSERT_EQ(GDALRasterIO(band, GF_Read, 0, 0, 6, 5, px.data(), 6, 5, GDT_Float32, 0, 0), CE_None);
    // Bottom row (row 4) is iy = 0: node (0, 0) unknown, node (3, 0) = 0.3 + 100.
    EXPECT_FLOAT_EQ(px[4 * 6 + 0], kDtmNodata);
    EXPECT_NEAR(px[4 * 6 + 3], 100.3, 1e-4);
    // Top row is iy = 4: node (5, 4) = 0.5 + 0.04 + 100.
    EXPECT_NEAR(px[0 * 6 + 5], 100.54, 1e-4);
    EXPECT_NE(GDALGetProjectionRef(g.ds), nullptr);
    EXPECT_NE(std::string(GDALGetProjectionRef(g.ds)).find("32633"), std::string::npos);
  }
  if (!have_tool("gdalinfo"))
    GTEST_SKIP() << "gdalinfo not installed (gdal-bin): GDAL read-back only";
  const std::string info = run("gdalinfo " + path);
  EXPECT_NE(info.find("Driver: GTiff"), std::string::npos) << info;
  EXPECT_NE(info.find("Size is 6, 5"), std::string::npos) << info;
  EXPECT_NE(info.find("NoData Value=-9999"), std::string::npos) << info;
}

}  // namespace
}  // namespace sylva::exports
