// Hesai PandarXT32 parser and decoder (see xt32_packet.hpp for the layout and timing).
#include "drivers/lidar/xt32_packet.hpp"

#include <cmath>

#include "drivers/lidar/wire.hpp"

namespace sylva::lidar {
namespace {

std::string packet_name(std::uint64_t index) { return "packet " + std::to_string(index); }

bool known_return_mode(std::uint8_t mode) {
  switch (static_cast<Xt32ReturnMode>(mode)) {
    case Xt32ReturnMode::kFirst:
    case Xt32ReturnMode::kStrongest:
    case Xt32ReturnMode::kLast:
    case Xt32ReturnMode::kDualLastStrongest:
    case Xt32ReturnMode::kDualFirstLast:
    case Xt32ReturnMode::kDualFirstStrongest:
      return true;
  }
  return false;
}

bool is_dual(Xt32ReturnMode mode) {
  return mode == Xt32ReturnMode::kDualLastStrongest || mode == Xt32ReturnMode::kDualFirstLast ||
         mode == Xt32ReturnMode::kDualFirstStrongest;
}

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

}  // namespace

Result<Xt32Packet> parse_xt32(std::span<const std::byte> b, std::uint64_t packet_index) {
  using wire::hex;
  const std::string name = packet_name(packet_index);
  if (b.size() != kXt32PacketBytes) {
    return fail(ErrorCode::kParse, name + ": size " + std::to_string(b.size()) +
                                       " bytes, expected " + std::to_string(kXt32PacketBytes) +
                                       " (PandarXT32, protocol 6.1)");
  }
  if (wire::u8(b, 0) != 0xEE || wire::u8(b, 1) != 0xFF) {
    return fail(ErrorCode::kParse, name + ": pre-header " + hex(wire::u8(b, 0), 2) + " " +
                                       hex(wire::u8(b, 1), 2) + ", expected 0xEE 0xFF");
  }
  Xt32Packet p;
  p.protocol_major = wire::u8(b, 2);
  p.protocol_minor = wire::u8(b, 3);
  if (p.protocol_major != 6 || p.protocol_minor != 1) {
    return fail(ErrorCode::kUnsupported, name + ": protocol " + std::to_string(p.protocol_major) +
                                             "." + std::to_string(p.protocol_minor) +
                                             ", expected 6.1");
  }
  p.laser_count = wire::u8(b, 6);
  p.block_count = wire::u8(b, 7);
  p.header_reserved = wire::u8(b, 8);
  p.distance_unit_mm = wire::u8(b, 9);
  p.return_count = wire::u8(b, 10);
  p.flags = wire::u8(b, 11);
  if (p.laser_count != kXt32Channels) {
    return fail(ErrorCode::kParse,
                name + ": header laser count " + std::to_string(p.laser_count) + ", expected 32");
  }
  if (p.block_count != kXt32Blocks) {
    return fail(ErrorCode::kParse,
                name + ": header block count " + std::to_string(p.block_count) + ", expected 8");
  }
  if (p.distance_unit_mm == 0) {
    return fail(ErrorCode::kParse, name + ": header distance unit 0, expected 4 (mm)");
  }
  if (p.return_count != 1 && p.return_count != 2) {
    return fail(ErrorCode::kParse, name + ": header return count " +
                                       std::to_string(p.return_count) + ", expected 1 or 2");
  }
  for (std::size_t k = 0; k < kXt32Blocks; ++k) {
    const std::size_t at = kXt32BodyOffset + k * kXt32BlockBytes;
    Xt32Block& block = p.blocks[k];
    block.azimuth = wire::le16(b, at);
    if (block.azimuth >= 36000) {
      return fail(ErrorCode::kParse, name + ": block " + std::to_string(k) + " azimuth " +
                                         std::to_string(block.azimuth) +
                                         ", expected 0..35999 (0.01 degree)");
    }
    for (std::size_t c = 0; c < kXt32Channels; ++c) {
      const std::size_t u = at + 2 + 4 * c;
      block.units[c] = Xt32Unit{wire::le16(b, u), wire::u8(b, u + 2), wire::u8(b, u + 3)};
    }
  }
  const std::size_t t = kXt32TailOffset;
  for (std::size_t i = 0; i < p.tail_reserved.size(); ++i) p.tail_reserved[i] = wire::u8(b, t + i);
  const std::uint8_t mode = wire::u8(b, t + 10);
  if (!known_return_mode(mode)) {
    return fail(ErrorCode::kParse, name + ": tail return mode " + hex(mode, 2) +
                                       ", expected 0x33, 0x37, 0x38, 0x39, 0x3B or 0x3C");
  }
  p.return_mode = static_cast<Xt32ReturnMode>(mode);
  if ((p.return_count == 2) != is_dual(p.return_mode)) {
    return fail(ErrorCode::kParse, name + ": header return count " +
                                       std::to_string(p.return_count) + " but tail return mode " +
                                       hex(mode, 2));
  }
  if (p.return_count == 2) {
    for (std::size_t k = 1; k < kXt32Blocks; k += 2) {
      if (p.blocks[k].azimuth != p.blocks[k - 1].azimuth) {
        return fail(ErrorCode::kParse, name + ": block " + std::to_string(k) + " azimuth " +
                                           std::to_string(p.blocks[k].azimuth) + ", expected " +
                                           std::to_string(p.blocks[k - 1].azimuth) +
                                           " (the same as block " + std::to_string(k - 1) +
                                           " in dual return)");
      }
    }
  }
  p.motor_speed_rpm = wire::le16(b, t + 11);
  for (std::size_t i = 0; i < 6; ++i) p.date_time[i] = wire::u8(b, t + 13 + i);
  const auto& dt = p.date_time;
  if (dt[1] < 1 || dt[1] > 12 || dt[2] < 1 || dt[2] > 31 || dt[3] > 23 || dt[4] > 59 ||
      dt[5] > 60) {
    return fail(ErrorCode::kParse,
                name + ": tail date-time " + std::to_string(dt[0]) + " " + std::to_string(dt[1]) +
                    " " + std::to_string(dt[2]) + " " + std::to_string(dt[3]) + ":" +
                    std::to_string(dt[4]) + ":" + std::to_string(dt[5]) +
                    ", expected year-1900, month 1-12, day 1-31, hour, minute, second");
  }
  p.timestamp_us = wire::le32(b, t + 19);
  if (p.timestamp_us >= 1'000'000) {
    return fail(ErrorCode::kParse, name + ": tail timestamp " + std::to_string(p.timestamp_us) +
                                       " us, expected below 1000000 (within the second)");
  }
  p.factory_info = wire::u8(b, t + 23);
  p.udp_sequence = wire::le32(b, t + 24);
  return p;
}

StampNs xt32_packet_stamp_ns(const Xt32Packet& p) {
  const auto& dt = p.date_time;
  const std::int64_t days =
      wire::days_from_civil(1900 + static_cast<std::int64_t>(dt[0]), dt[1], dt[2]);
  const std::int64_t seconds = days * 86400 + dt[3] * 3600 + dt[4] * 60 + dt[5];
  return seconds * 1'000'000'000 + static_cast<std::int64_t>(p.timestamp_us) * 1000;
}

std::int64_t xt32_block_offset_ns(std::size_t block, std::size_t return_count) {
  const auto behind = static_cast<std::int64_t>((kXt32Blocks - 1 - block) / return_count);
  return kXt32LastBlockOffsetNs - kXt32BlockPeriodNs * behind;
}

Status decode_xt32(const Xt32Packet& p, const SensorModel& model, const DecodeOptions& options,
                   PacketPoints& out) {
  out.clear();
  if (model.model != LidarModel::kHesaiXt32 || model.channel_count != kXt32Channels) {
    return fail(ErrorCode::kInvalidArgument,
                "decode_xt32: the sensor model is not a 32-channel XT32");
  }
  out.stamp_ns = xt32_packet_stamp_ns(p);
  out.has_sequence = (p.flags & 0x01u) != 0;
  out.sequence = p.udp_sequence;
  const std::size_t n_returns = p.return_count;
  const std::size_t columns = kXt32Blocks / n_returns;
  out.column_count = static_cast<std::uint32_t>(columns);
  out.first_column_azimuth_deg = static_cast<float>(p.blocks[0].azimuth) / 100.0f;
  out.last_column_azimuth_deg = static_cast<float>(p.blocks[kXt32Blocks - 1].azimuth) / 100.0f;
  const int step_centideg = (static_cast<int>(p.blocks[n_returns].azimuth) -
                             static_cast<int>(p.blocks[0].azimuth) + 36000) %
                            36000;
  out.block_step_deg = static_cast<float>(step_centideg) / 100.0f;
  const auto ring = rings_by_elevation(model);
  const double unit_m = static_cast<double>(p.distance_unit_mm) * 1e-3;
  const double min_range = std::max(options.min_range_m, model.min_range_m);
  const double max_range = std::min(options.max_range_m, model.max_range_m);
  // In a dual packet, block 2k holds the last (or first) return and 2k+1 the strongest (or last).
  const bool second_is_strongest = p.return_mode == Xt32ReturnMode::kDualLastStrongest ||
                                   p.return_mode == Xt32ReturnMode::kDualFirstStrongest;
  // A channel's elevation is fixed: its cosine and sine once per packet, not once per point.
  std::array<double, kXt32Channels> cos_e{}, sin_e{};
  for (std::size_t c = 0; c < kXt32Channels; ++c) {
    const double e = static_cast<double>(model.channels[c].elevation_deg) * kDegToRad;
    cos_e[c] = std::cos(e);
    sin_e[c] = std::sin(e);
  }
  for (std::size_t col = 0; col < columns; ++col) {
    const std::size_t first_block = col * n_returns;
    const double column_azimuth = static_cast<double>(p.blocks[first_block].azimuth) / 100.0;
    for (std::size_t c = 0; c < kXt32Channels; ++c) {
      const ChannelGeometry& geo = model.channels[c];
      for (std::size_t r = 0; r < n_returns; ++r) {
        const std::size_t blk = first_block + r;
        const Xt32Unit& unit = p.blocks[blk].units[c];
        if (unit.distance == 0) continue;
        const double distance = static_cast<double>(unit.distance) * unit_m;
        std::uint8_t return_index = 0;
        if (n_returns == 2) {
          const Xt32Unit& other = p.blocks[first_block + 1 - r].units[c];
          const double other_m = static_cast<double>(other.distance) * unit_m;
          // Which of the two this is: index 0 = strongest (or first), 1 = last (or second).
          if (other.distance == 0) {
            return_index = 0;  // the only echo of this firing
          } else if (second_is_strongest) {
            const bool this_strongest = r == 1 ? unit.reflectivity >= other.reflectivity
                                               : unit.reflectivity > other.reflectivity;
            return_index = this_strongest ? 0 : 1;
          } else {
            return_index = r == 0 ? 0 : 1;
          }
          if (options.return_mode == ReturnMode::kStrongest && return_index != 0) {
            ++out.skipped_returns;
            continue;
          }
          if (options.return_mode == ReturnMode::kLast && r != (second_is_strongest ? 0u : 1u)) {
            ++out.skipped_returns;
            continue;
          }
          if (options.return_mode == ReturnMode::kDual && r == 0 && other.distance != 0 &&
              std::fabs(other_m - distance) <
                  std::max(options.dual_return_distance_threshold_m, 1e-9)) {
            ++out.skipped_returns;  // a duplicate of the second block's return
            continue;
          }
        } else {
          return_index = p.return_mode == Xt32ReturnMode::kLast ? 1 : 0;
        }
        if (distance < min_range || distance > max_range) {
          ++out.dropped_points;
          continue;
        }
        double azimuth = column_azimuth + static_cast<double>(geo.azimuth_offset_deg);
        azimuth = std::fmod(azimuth, 360.0);
        if (azimuth < 0.0) azimuth += 360.0;
        if (!in_fov(azimuth, options.fov_min_deg, options.fov_max_deg)) {
          ++out.dropped_points;
          continue;
        }
        const double a = azimuth * kDegToRad;
        const auto dir =
            beam_direction(LidarModel::kHesaiXt32, cos_e[c], sin_e[c], std::cos(a), std::sin(a));
        DecodedPoint& dp = out.points[out.count++];
        dp.point.x_m = static_cast<float>(distance * dir[0]);
        dp.point.y_m = static_cast<float>(distance * dir[1]);
        dp.point.z_m = static_cast<float>(distance * dir[2]);
        dp.point.intensity = static_cast<float>(unit.reflectivity);
        dp.point.time_offset_ns =
            static_cast<std::int32_t>(xt32_block_offset_ns(blk, n_returns) + geo.fire_offset_ns);
        dp.point.ring = ring[c];
        dp.point.return_index = return_index;
        dp.azimuth_deg = static_cast<float>(azimuth);
        dp.column_azimuth_deg = static_cast<float>(column_azimuth);
        dp.distance_m = static_cast<float>(distance);
        dp.block = static_cast<std::uint8_t>(blk);
        dp.channel = static_cast<std::uint8_t>(c);
      }
    }
  }
  return ok_status();
}

}  // namespace sylva::lidar
