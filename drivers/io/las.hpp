// LAS 1.0-1.4 (uncompressed, point data record formats 0-10) in, LAS 1.4 format 6 out.
//
// The reader keeps x y z (int32 * scale + offset, in double, then relative to a chosen offset),
// intensity, classification and GPS time; all other point attributes, VLRs and EVLRs are skipped.
// The writer stores an optional per-point tree id as an extra-bytes field `tree_id` (uint32)
// described by a LASF_Spec record-4 VLR, the convention other forest tools read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "drivers/io/point_cloud_io.hpp"

namespace sylva::io {

/// The public-header fields the reader relies on (exposed for tests and `sylva convert`).
struct LasHeader {
  std::uint8_t version_major = 0;
  std::uint8_t version_minor = 0;
  std::uint16_t header_size = 0;
  std::uint32_t offset_to_point_data = 0;
  std::uint32_t vlr_count = 0;
  std::uint8_t point_format = 0;
  std::uint16_t record_length = 0;
  std::uint64_t point_count = 0;  ///< the 1.4 64-bit count when set, else the legacy count
  double scale[3] = {0, 0, 0};
  double offset[3] = {0, 0, 0};
  double min_m[3] = {0, 0, 0};
  double max_m[3] = {0, 0, 0};
  std::uint64_t evlr_start = 0;  ///< 1.4 only
  std::uint32_t evlr_count = 0;  ///< 1.4 only
};

/// The size in bytes of a point record of format 0-10 without extra bytes; 0 for other formats.
std::size_t las_format_record_size(std::uint8_t point_format);

/// Parses and checks the public header (and that the VLRs fit before the point data).
Result<LasHeader> parse_las_header(std::span<const std::byte> bytes,
                                   const std::string& source_name);

/// Parses a whole LAS file held in memory. Never reads outside `bytes`; a file with fewer point
/// records than its header declares is an error that says how many records were complete.
Result<CloudData> parse_las(std::span<const std::byte> bytes, const std::string& source_name);

/// The values of one extra-bytes field (LAS 1.4 extra-bytes VLR, e.g. `tree_id`) per point, in
/// file order, as double with the descriptor's scale and offset applied when its options say so.
/// Errors when the file has no such field or its descriptor does not fit the record.
Result<std::vector<double>> parse_las_extra_field(std::span<const std::byte> bytes,
                                                  const std::string& field_name,
                                                  const std::string& source_name);

/// Reads a LAS file from disk (see parse_las).
Result<CloudData> read_las(const std::string& path);

/// Writes LAS 1.4, point format 6, scale 1 mm, offset = cloud.offset_m. With `tree_ids` (one per
/// point) each record carries 4 extra bytes: the uint32 `tree_id`, described by an extra-bytes
/// VLR. Fails (writing nothing) on non-finite coordinates, which LAS cannot store.
Status write_las(const std::string& path, const CloudData& cloud,
                 std::optional<std::span<const std::uint32_t>> tree_ids = std::nullopt);

/// The points of a LAS file to write, as views of the caller's arrays (nothing is copied):
/// coordinates relative to offset_m; each optional field is empty or holds one entry per point.
struct LasPointsView {
  Point3d offset_m{};
  std::span<const Point3f> points;
  std::span<const float> intensity;
  std::span<const std::uint8_t> classification;
  std::span<const double> gps_time_s;
  std::optional<std::span<const std::uint32_t>> tree_ids;
};

/// For streaming a large cloud: encode_las_header() checks every coordinate (the bounds go in the
/// header) and appends the header and VLR to `out`; encode_las_records() then appends the records
/// of points [begin, end). Header plus all records, in any number of pieces, are encode_las's
/// bytes. The header fails (appending nothing) as write_las does. encode_las_records() trusts
/// that check: call it only for a view whose header succeeded (it would store a coordinate LAS
/// cannot hold as 0), with begin <= end.
Status encode_las_header(const LasPointsView& view, const std::string& target_name,
                         std::vector<std::byte>& out);
void encode_las_records(const LasPointsView& view, std::size_t begin, std::size_t end,
                        std::vector<std::byte>& out);
/// The most bytes encode_las_header() appends (the 1.4 header and the tree-id VLR).
inline constexpr std::size_t kLasMaxHeaderBytes = 375 + 54 + 192;
/// The bytes of one point record of `view` (30, or 34 with tree ids).
std::size_t las_record_length(const LasPointsView& view);

/// Serialises as write_las does, into memory.
Result<std::vector<std::byte>> encode_las(const CloudData& cloud,
                                          std::optional<std::span<const std::uint32_t>> tree_ids,
                                          const std::string& target_name);

}  // namespace sylva::io
