// LAS reader and writer (see las.hpp). Field offsets follow the ASPRS LAS 1.4 R15 specification.
#include "drivers/io/las.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "drivers/io/byte_io.hpp"

namespace sylva::io {
namespace {

constexpr std::size_t kHeaderSize12 = 227;  // versions 1.0-1.2
constexpr std::size_t kHeaderSize13 = 235;  // + start of waveform data
constexpr std::size_t kHeaderSize14 = 375;  // + EVLRs, 64-bit counts
constexpr std::size_t kVlrHeaderSize = 54;
constexpr std::size_t kEvlrHeaderSize = 60;
constexpr std::size_t kExtraBytesDescriptorSize = 192;
static_assert(kLasMaxHeaderBytes == kHeaderSize14 + kVlrHeaderSize + kExtraBytesDescriptorSize);

std::string field_error(const std::string& source, const std::string& field,
                        const std::string& what) {
  return source + ": header field '" + field + "' " + what;
}

/// Formats 0-5 keep the classification in the low 5 bits of byte 15, 6-10 in the full byte 16.
struct FormatLayout {
  std::size_t classification_at = 15;
  std::uint8_t classification_mask = 0x1f;
  std::size_t gps_time_at = 0;  // 0: none
};

FormatLayout layout_of(std::uint8_t format) {
  FormatLayout layout;
  if (format >= 6) {
    layout.classification_at = 16;
    layout.classification_mask = 0xff;
    layout.gps_time_at = 22;
  } else if (format == 1 || format >= 3) {
    layout.gps_time_at = 20;
  }
  return layout;
}

}  // namespace

std::size_t las_format_record_size(std::uint8_t point_format) {
  static constexpr std::size_t kSizes[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  return point_format < std::size(kSizes) ? kSizes[point_format] : 0;
}

Result<LasHeader> parse_las_header(std::span<const std::byte> bytes,
                                   const std::string& source_name) {
  const std::size_t size = bytes.size();
  if (size == 0) return fail(ErrorCode::kTruncated, source_name + ": empty file (expected LAS)");
  if (size < 4 || std::memcmp(bytes.data(), "LASF", 4) != 0) {
    return fail(ErrorCode::kParse,
                source_name + ": file signature is not \"LASF\" (not a LAS file)");
  }
  if (size < kHeaderSize12) {
    return fail(ErrorCode::kTruncated, source_name + ": file of " + std::to_string(size) +
                                           " bytes ends inside the LAS public header (" +
                                           std::to_string(kHeaderSize12) + " bytes at least)");
  }
  const std::byte* b = bytes.data();
  LasHeader h;
  h.version_major = load_le<std::uint8_t>(b + 24);
  h.version_minor = load_le<std::uint8_t>(b + 25);
  if (h.version_major != 1 || h.version_minor > 4) {
    return fail(ErrorCode::kUnsupported,
                field_error(source_name, "version",
                            "= " + std::to_string(h.version_major) + "." +
                                std::to_string(h.version_minor) + ": expected 1.0 to 1.4"));
  }
  h.header_size = load_le<std::uint16_t>(b + 94);
  h.offset_to_point_data = load_le<std::uint32_t>(b + 96);
  h.vlr_count = load_le<std::uint32_t>(b + 100);
  h.point_format = load_le<std::uint8_t>(b + 104);
  h.record_length = load_le<std::uint16_t>(b + 105);
  const std::uint32_t legacy_count = load_le<std::uint32_t>(b + 107);
  for (int i = 0; i < 3; ++i) {
    h.scale[i] = load_le<double>(b + 131 + 8 * i);
    h.offset[i] = load_le<double>(b + 155 + 8 * i);
    h.max_m[i] = load_le<double>(b + 179 + 16 * i);
    h.min_m[i] = load_le<double>(b + 187 + 16 * i);
  }
  const std::size_t minimum_header = h.version_minor >= 4   ? kHeaderSize14
                                     : h.version_minor == 3 ? kHeaderSize13
                                                            : kHeaderSize12;
  if (h.header_size < minimum_header) {
    return fail(ErrorCode::kParse,
                field_error(source_name, "header size",
                            "= " + std::to_string(h.header_size) + " is smaller than the " +
                                std::to_string(minimum_header) + " bytes of a LAS 1." +
                                std::to_string(h.version_minor) + " header"));
  }
  if (h.header_size > size) {
    return fail(ErrorCode::kTruncated,
                field_error(source_name, "header size",
                            "= " + std::to_string(h.header_size) + " is beyond the file size " +
                                std::to_string(size)));
  }
  if (h.offset_to_point_data > size) {
    return fail(ErrorCode::kTruncated,
                field_error(source_name, "offset to point data",
                            "= " + std::to_string(h.offset_to_point_data) +
                                " is beyond the file size " + std::to_string(size)));
  }
  if (h.offset_to_point_data < h.header_size) {
    return fail(ErrorCode::kParse, field_error(source_name, "offset to point data",
                                               "= " + std::to_string(h.offset_to_point_data) +
                                                   " is inside the header (header size " +
                                                   std::to_string(h.header_size) + ")"));
  }
  h.point_count = legacy_count;
  if (h.version_minor >= 4) {
    h.evlr_start = load_le<std::uint64_t>(b + 235);
    h.evlr_count = load_le<std::uint32_t>(b + 243);
    const std::uint64_t count64 = load_le<std::uint64_t>(b + 247);
    // LAS 1.4 makes the 64-bit count authoritative; some writers fill only the legacy one.
    if (count64 != 0) h.point_count = count64;
  }
  if ((h.point_format & 0xc0) != 0) {
    return fail(ErrorCode::kUnsupported,
                field_error(source_name, "point data format",
                            "= " + std::to_string(h.point_format) +
                                " has the LAZ compression bits set: decompress to LAS first"));
  }
  const std::size_t format_size = las_format_record_size(h.point_format);
  if (format_size == 0) {
    return fail(ErrorCode::kUnsupported,
                field_error(source_name, "point data format",
                            "= " + std::to_string(h.point_format) + ": expected 0 to 10"));
  }
  if (h.record_length < format_size) {
    return fail(ErrorCode::kParse,
                field_error(source_name, "point data record length",
                            "= " + std::to_string(h.record_length) + " is smaller than the " +
                                std::to_string(format_size) + " bytes of point format " +
                                std::to_string(h.point_format)));
  }
  for (int i = 0; i < 3; ++i) {
    if (!(std::isfinite(h.scale[i]) && h.scale[i] != 0.0) || !std::isfinite(h.offset[i])) {
      static constexpr const char* kAxis[] = {"x", "y", "z"};
      return fail(ErrorCode::kParse,
                  field_error(source_name, std::string(kAxis[i]) + " scale factor / offset",
                              "must be finite and the scale non-zero"));
    }
  }
  // Walk the VLRs: each must end before the point data (their contents are skipped).
  std::size_t at = h.header_size;
  for (std::uint32_t i = 0; i < h.vlr_count; ++i) {
    if (at + kVlrHeaderSize > h.offset_to_point_data) {
      return fail(ErrorCode::kParse, source_name + ": VLR " + std::to_string(i) + " of " +
                                         std::to_string(h.vlr_count) + " at byte " +
                                         std::to_string(at) +
                                         " runs past the offset to point data " +
                                         std::to_string(h.offset_to_point_data));
    }
    at += kVlrHeaderSize + load_le<std::uint16_t>(b + at + 20);
    if (at > h.offset_to_point_data) {
      return fail(ErrorCode::kParse, source_name + ": VLR " + std::to_string(i) + " of " +
                                         std::to_string(h.vlr_count) + " ends at byte " +
                                         std::to_string(at) + ", past the offset to point data " +
                                         std::to_string(h.offset_to_point_data));
    }
  }
  return h;
}

Result<CloudData> parse_las(std::span<const std::byte> bytes, const std::string& source_name) {
  auto parsed = parse_las_header(bytes, source_name);
  if (!parsed) return std::move(parsed).error();
  const LasHeader& h = *parsed;
  const std::size_t available = bytes.size() - h.offset_to_point_data;
  const std::uint64_t complete = available / h.record_length;
  // Checked before reserving anything, so a lying count cannot make us allocate.
  if (complete < h.point_count) {
    return fail(ErrorCode::kTruncated,
                source_name + ": header declares " + std::to_string(h.point_count) +
                    " point records of " + std::to_string(h.record_length) + " bytes but only " +
                    std::to_string(complete) + " are complete in the file (" +
                    std::to_string(available) + " bytes after the offset to point data)");
  }
  const std::size_t n = static_cast<std::size_t>(h.point_count);
  // EVLRs (1.4) follow the point data; their contents are skipped, but they must lie after the
  // points and inside the file, or the header is lying about one of them.
  if (h.evlr_count > 0) {
    const std::uint64_t points_end = h.offset_to_point_data + h.point_count * h.record_length;
    if (h.evlr_start < points_end || h.evlr_start > bytes.size()) {
      return fail(ErrorCode::kParse,
                  field_error(source_name, "start of first EVLR",
                              "= " + std::to_string(h.evlr_start) +
                                  " is not between the end of the point data " +
                                  std::to_string(points_end) + " and the file size " +
                                  std::to_string(bytes.size())));
    }
    std::uint64_t at = h.evlr_start;
    for (std::uint32_t i = 0; i < h.evlr_count; ++i) {
      const std::uint64_t length =
          at + kEvlrHeaderSize <= bytes.size() ? load_le<std::uint64_t>(bytes.data() + at + 20) : 0;
      if (at + kEvlrHeaderSize > bytes.size() || length > bytes.size() - at - kEvlrHeaderSize) {
        return fail(ErrorCode::kTruncated, source_name + ": EVLR " + std::to_string(i) + " of " +
                                               std::to_string(h.evlr_count) + " at byte " +
                                               std::to_string(at) + " runs past the file size " +
                                               std::to_string(bytes.size()));
      }
      at += kEvlrHeaderSize + length;
    }
  }
  const FormatLayout layout = layout_of(h.point_format);
  const std::byte* base = bytes.data() + h.offset_to_point_data;

  auto coordinate = [&](std::size_t i, int axis) {
    const std::int32_t raw = load_le<std::int32_t>(base + i * h.record_length + 4 * axis);
    return static_cast<double>(raw) * h.scale[axis] + h.offset[axis];
  };
  // The offset comes from the records' own bounding box: the header's box may be stale.
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::numeric_limits<double>::infinity();
    hi[a] = -std::numeric_limits<double>::infinity();
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      const double v = coordinate(i, a);
      lo[a] = std::min(lo[a], v);
      hi[a] = std::max(hi[a], v);
    }
  }
  CloudData cloud;
  cloud.format = "las " + std::to_string(h.version_major) + "." + std::to_string(h.version_minor) +
                 " format " + std::to_string(h.point_format);
  if (n > 0) {
    const Point3d box[2] = {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
    cloud.offset_m = choose_offset(box);
  }
  cloud.points.resize(n);
  cloud.intensity.resize(n);
  cloud.classification.resize(n);
  if (layout.gps_time_at != 0) cloud.gps_time_s.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::byte* record = base + i * h.record_length;
    cloud.points[i] = {static_cast<float>(coordinate(i, 0) - cloud.offset_m.x_m),
                       static_cast<float>(coordinate(i, 1) - cloud.offset_m.y_m),
                       static_cast<float>(coordinate(i, 2) - cloud.offset_m.z_m)};
    cloud.intensity[i] = static_cast<float>(load_le<std::uint16_t>(record + 12));
    cloud.classification[i] = static_cast<std::uint8_t>(
        load_le<std::uint8_t>(record + layout.classification_at) & layout.classification_mask);
    if (layout.gps_time_at != 0) cloud.gps_time_s[i] = load_le<double>(record + layout.gps_time_at);
  }
  return cloud;
}

Result<std::vector<double>> parse_las_extra_field(std::span<const std::byte> bytes,
                                                  const std::string& field_name,
                                                  const std::string& source_name) {
  auto parsed = parse_las_header(bytes, source_name);
  if (!parsed) return std::move(parsed).error();
  const LasHeader& h = *parsed;
  const std::byte* b = bytes.data();
  // Sizes of extra-bytes data types 1-10 (LAS 1.4 R15 table 25); type 0 gives its size in options.
  static constexpr std::size_t kTypeSize[] = {0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
  std::size_t field_at = las_format_record_size(h.point_format);  // extra bytes start here
  std::size_t at = h.header_size;
  for (std::uint32_t v = 0; v < h.vlr_count; ++v) {  // bounds checked by parse_las_header
    const std::size_t length = load_le<std::uint16_t>(b + at + 20);
    const bool extra_bytes =
        std::memcmp(b + at + 2, "LASF_Spec", 9) == 0 && load_le<std::uint16_t>(b + at + 18) == 4;
    const std::size_t payload = at + kVlrHeaderSize;
    at = payload + length;
    if (!extra_bytes) continue;
    for (std::size_t d = 0; d + kExtraBytesDescriptorSize <= length;
         d += kExtraBytesDescriptorSize) {
      const std::byte* descriptor = b + payload + d;
      const unsigned type = load_le<std::uint8_t>(descriptor + 2);
      const unsigned options = load_le<std::uint8_t>(descriptor + 3);
      if (type > 10) {
        return fail(ErrorCode::kUnsupported, source_name + ": extra-bytes descriptor " +
                                                 std::to_string(d / kExtraBytesDescriptorSize) +
                                                 ": data type " + std::to_string(type) +
                                                 " (deprecated array types are not supported)");
      }
      const std::size_t size = type == 0 ? options : kTypeSize[type];
      char name[33] = {};
      std::memcpy(name, descriptor + 4, 32);
      if (field_name != name) {
        field_at += size;
        continue;
      }
      if (type == 0) {
        return fail(ErrorCode::kUnsupported,
                    source_name + ": extra-bytes field '" + field_name + "' is untyped (type 0)");
      }
      if (field_at + size > h.record_length) {
        return fail(ErrorCode::kParse, source_name + ": extra-bytes field '" + field_name +
                                           "' at record byte " + std::to_string(field_at) +
                                           " does not fit the record length " +
                                           std::to_string(h.record_length));
      }
      const std::size_t available = bytes.size() - h.offset_to_point_data;
      if (available / h.record_length < h.point_count) {
        return fail(ErrorCode::kTruncated, source_name + ": header declares " +
                                               std::to_string(h.point_count) +
                                               " point records but fewer are complete");
      }
      const double scale = (options & 0x08) != 0 ? load_le<double>(descriptor + 112) : 1.0;
      const double offset = (options & 0x10) != 0 ? load_le<double>(descriptor + 136) : 0.0;
      std::vector<double> values(static_cast<std::size_t>(h.point_count));
      for (std::size_t i = 0; i < values.size(); ++i) {
        const std::byte* p = b + h.offset_to_point_data + i * h.record_length + field_at;
        double raw = 0;
        switch (type) {
          case 1:
            raw = load_le<std::uint8_t>(p);
            break;
          case 2:
            raw = load_le<std::int8_t>(p);
            break;
          case 3:
            raw = load_le<std::uint16_t>(p);
            break;
          case 4:
            raw = load_le<std::int16_t>(p);
            break;
          case 5:
            raw = load_le<std::uint32_t>(p);
            break;
          case 6:
            raw = load_le<std::int32_t>(p);
            break;
          case 7:
            raw = static_cast<double>(load_le<std::uint64_t>(p));
            break;
          case 8:
            raw = static_cast<double>(load_le<std::int64_t>(p));
            break;
          case 9:
            raw = static_cast<double>(load_le<float>(p));
            break;
          default:
            raw = load_le<double>(p);
            break;
        }
        values[i] = raw * scale + offset;
      }
      return values;
    }
  }
  return fail(ErrorCode::kNotFound,
              source_name + ": no extra-bytes field '" + field_name + "' in the LAS VLRs");
}

Result<CloudData> read_las(const std::string& path) {
  auto bytes = read_whole_file(path);
  if (!bytes) return std::move(bytes).error();
  return parse_las(*bytes, path);
}

namespace {

constexpr double kLasScale = 0.001;  // 1 mm, the resolution of the readers' float offsets anyway

// The int32 steps of a relative coordinate (and the rounded double they come from, whose sign
// of zero the header's bounds keep); false when LAS cannot store it.
bool las_steps(float rel, std::int32_t& steps_out, double* rounded = nullptr) {
  const double steps = std::round(static_cast<double>(rel) / kLasScale);
  if (!std::isfinite(steps) || std::abs(steps) > 2147483647.0) return false;
  steps_out = static_cast<std::int32_t>(steps);
  if (rounded != nullptr) *rounded = steps;
  return true;
}

}  // namespace

Status encode_las_header(const LasPointsView& view, const std::string& target_name,
                         std::vector<std::byte>& out) {
  const std::size_t n = view.points.size();
  if (view.tree_ids && view.tree_ids->size() != n) {
    return fail(ErrorCode::kInvalidArgument, target_name + ": " +
                                                 std::to_string(view.tree_ids->size()) +
                                                 " tree ids for " + std::to_string(n) + " points");
  }
  const double offset[3] = {view.offset_m.x_m, view.offset_m.y_m, view.offset_m.z_m};
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const float rel[3] = {view.points[i].x_m, view.points[i].y_m, view.points[i].z_m};
    for (int a = 0; a < 3; ++a) {
      std::int32_t steps = 0;
      double rounded = 0.0;
      if (!las_steps(rel[a], steps, &rounded)) {
        return fail(ErrorCode::kInvalidArgument,
                    target_name + ": point " + std::to_string(i) +
                        " has a non-finite or out-of-range coordinate, which LAS cannot store");
      }
      const double v = rounded * kLasScale + offset[a];
      if (i == 0 || v < lo[a]) lo[a] = v;
      if (i == 0 || v > hi[a]) hi[a] = v;
    }
  }
  const bool with_ids = view.tree_ids.has_value();
  const std::uint32_t vlr_bytes =
      with_ids ? static_cast<std::uint32_t>(kVlrHeaderSize + kExtraBytesDescriptorSize) : 0;
  const auto record_length = static_cast<std::uint16_t>(las_record_length(view));
  // Public header, LAS 1.4.
  store_fixed_string(out, "LASF", 4);
  store_le<std::uint16_t>(out, 0);  // file source id
  // Global encoding bit 4: coordinate system as WKT (required for formats 6-10; none is given).
  store_le<std::uint16_t>(out, 1u << 4);
  store_fixed_string(out, "", 16);  // project GUID
  store_le<std::uint8_t>(out, 1);
  store_le<std::uint8_t>(out, 4);
  store_fixed_string(out, "sylva", 32);            // system identifier
  store_fixed_string(out, "sylva write_las", 32);  // generating software
  store_le<std::uint16_t>(out, 0);                 // creation day of year (unknown)
  store_le<std::uint16_t>(out, 0);                 // creation year (unknown)
  store_le<std::uint16_t>(out, static_cast<std::uint16_t>(kHeaderSize14));
  store_le<std::uint32_t>(out, static_cast<std::uint32_t>(kHeaderSize14) + vlr_bytes);
  store_le<std::uint32_t>(out, with_ids ? 1 : 0);  // number of VLRs
  store_le<std::uint8_t>(out, 6);
  store_le<std::uint16_t>(out, record_length);
  store_le<std::uint32_t>(out, 0);  // legacy count: must be 0 for formats 6-10
  for (int i = 0; i < 5; ++i) store_le<std::uint32_t>(out, 0);
  for (int a = 0; a < 3; ++a) store_le<double>(out, kLasScale);
  for (int a = 0; a < 3; ++a) store_le<double>(out, offset[a]);
  for (int a = 0; a < 3; ++a) {
    store_le<double>(out, hi[a]);
    store_le<double>(out, lo[a]);
  }
  store_le<std::uint64_t>(out, 0);  // start of waveform data
  store_le<std::uint64_t>(out, 0);  // start of first EVLR
  store_le<std::uint32_t>(out, 0);  // number of EVLRs
  store_le<std::uint64_t>(out, n);
  store_le<std::uint64_t>(out, n);  // all points are single returns
  for (int i = 1; i < 15; ++i) store_le<std::uint64_t>(out, 0);
  if (with_ids) {
    // VLR header, then one extra-bytes descriptor (LAS 1.4 R15 table 24).
    store_le<std::uint16_t>(out, 0);
    store_fixed_string(out, "LASF_Spec", 16);
    store_le<std::uint16_t>(out, 4);
    store_le<std::uint16_t>(out, static_cast<std::uint16_t>(kExtraBytesDescriptorSize));
    store_fixed_string(out, "Extra bytes", 32);
    store_fixed_string(out, "", 2);  // reserved
    store_le<std::uint8_t>(out, 5);  // data type 5: unsigned long (uint32)
    store_le<std::uint8_t>(out, 0);  // options: no no_data, min, max, scale or offset
    store_fixed_string(out, "tree_id", 32);
    store_fixed_string(out, "", 4);   // unused
    store_fixed_string(out, "", 8);   // no_data
    store_fixed_string(out, "", 16);  // deprecated
    store_fixed_string(out, "", 8);   // min
    store_fixed_string(out, "", 16);  // deprecated
    store_fixed_string(out, "", 8);   // max
    store_fixed_string(out, "", 16);  // deprecated
    store_le<double>(out, 1.0);       // scale (unused: option bit not set)
    store_fixed_string(out, "", 16);  // deprecated
    store_le<double>(out, 0.0);       // offset (unused)
    store_fixed_string(out, "", 16);  // deprecated
    store_fixed_string(out, "tree id (0: none)", 32);
  }
  return ok_status();
}

void encode_las_records(const LasPointsView& view, std::size_t begin, std::size_t end,
                        std::vector<std::byte>& out) {
  const std::size_t n = view.points.size();
  end = std::min(end, n);
  const bool with_ids = view.tree_ids.has_value();
  for (std::size_t i = begin; i < end; ++i) {
    const float rel[3] = {view.points[i].x_m, view.points[i].y_m, view.points[i].z_m};
    for (int a = 0; a < 3; ++a) {
      std::int32_t steps = 0;
      (void)las_steps(rel[a], steps);  // checked by encode_las_header
      store_le<std::int32_t>(out, steps);
    }
    float intensity = view.intensity.size() == n ? view.intensity[i] : 0.0f;
    if (!std::isfinite(intensity)) intensity = 0.0f;
    store_le<std::uint16_t>(out, static_cast<std::uint16_t>(std::clamp(
                                     std::round(static_cast<double>(intensity)), 0.0, 65535.0)));
    store_le<std::uint8_t>(out, 0x11);  // return 1 of 1
    store_le<std::uint8_t>(out, 0);     // classification flags, scanner channel, direction, edge
    store_le<std::uint8_t>(out, view.classification.size() == n ? view.classification[i] : 0);
    store_le<std::uint8_t>(out, 0);   // user data
    store_le<std::int16_t>(out, 0);   // scan angle
    store_le<std::uint16_t>(out, 0);  // point source id
    store_le<double>(out, view.gps_time_s.size() == n ? view.gps_time_s[i] : 0.0);
    if (with_ids) store_le<std::uint32_t>(out, (*view.tree_ids)[i]);
  }
}

std::size_t las_record_length(const LasPointsView& view) { return 30 + (view.tree_ids ? 4 : 0); }

Result<std::vector<std::byte>> encode_las(const CloudData& cloud,
                                          std::optional<std::span<const std::uint32_t>> tree_ids,
                                          const std::string& target_name) {
  const LasPointsView view{cloud.offset_m,       cloud.points,     cloud.intensity,
                           cloud.classification, cloud.gps_time_s, tree_ids};
  std::vector<std::byte> out;
  out.reserve(kLasMaxHeaderBytes + cloud.points.size() * las_record_length(view));
  if (auto s = encode_las_header(view, target_name, out); !s) return std::move(s).error();
  encode_las_records(view, 0, cloud.points.size(), out);
  return out;
}

Status write_las(const std::string& path, const CloudData& cloud,
                 std::optional<std::span<const std::uint32_t>> tree_ids) {
  auto bytes = encode_las(cloud, tree_ids, path);
  if (!bytes) return std::move(bytes).error();
  return write_whole_file(path, *bytes);
}

}  // namespace sylva::io
