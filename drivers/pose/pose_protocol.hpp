// sylva's pose wire protocol (version 1): how an external SLAM system hands odometry samples and
// pose-graph updates to sylva in datagrams (UDP or a Unix datagram socket). Byte by byte in
// docs/PROTOCOL.md. Little endian; every datagram ends with a CRC-32 (IEEE 802.3) of everything
// before it; a pose graph larger than one datagram is split into fragments that name their index
// and count and are reassembled by PoseGraphAssembler.
//
//   header 16: magic "SYPS", version u8 (1), type u8 (1 odometry, 2 graph fragment), flags u16
//              (0), payload bytes u32, sender sequence u32
//   odometry payload 64: stamp_ns i64, x y z f64 (m), qw qx qy qz f64
//   graph fragment payload 32 + 64 n: graph_version u64, keyframe_total u32, fragment_index u16,
//              fragment_count u16, first_keyframe u32, keyframes_in_fragment u32, reserved u64 (0),
//              then n keyframes (stamp_ns i64, x y z, qw qx qy qz)
//   trailer 4: CRC-32 of bytes [0, 16 + payload bytes)
//
// Encoding and parsing are pure and allocate nothing.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "drivers/io/crc32.hpp"

namespace sylva::pose {

inline constexpr std::array<std::uint8_t, 4> kMagic = {'S', 'Y', 'P', 'S'};
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 16;
inline constexpr std::size_t kCrcBytes = 4;
inline constexpr std::size_t kPoseRecordBytes = 64;
inline constexpr std::size_t kOdometryPayloadBytes = kPoseRecordBytes;
inline constexpr std::size_t kFragmentHeaderBytes = 32;
/// Datagrams stay below a 1500-byte Ethernet MTU (IPv4 + UDP headers: 28 bytes).
inline constexpr std::size_t kMaxDatagramBytes = 1472;
/// 21 keyframes a fragment: 16 + 32 + 21 x 64 + 4 = 1396 bytes.
inline constexpr std::size_t kMaxKeyframesPerFragment =
    (kMaxDatagramBytes - kHeaderBytes - kFragmentHeaderBytes - kCrcBytes) / kPoseRecordBytes;
inline constexpr std::size_t kOdometryDatagramBytes =
    kHeaderBytes + kOdometryPayloadBytes + kCrcBytes;

enum class MessageType : std::uint8_t { kOdometry = 1, kGraphFragment = 2 };

/// One fragment of a pose-graph update; `keyframes` views the datagram (parse) or the caller's
/// array (encode).
struct GraphFragment {
  std::uint64_t graph_version = 0;
  std::uint32_t keyframe_total = 0;
  std::uint16_t fragment_index = 0;
  std::uint16_t fragment_count = 1;
  std::uint32_t first_keyframe = 0;
  std::uint32_t keyframes_in_fragment = 0;
  std::span<const std::byte> keyframe_bytes;  ///< parse: 64 x keyframes_in_fragment bytes
};

struct Message {
  MessageType type = MessageType::kOdometry;
  std::uint32_t sequence = 0;  ///< the sender's datagram counter
  StampedPose odometry{};      ///< kOdometry
  GraphFragment fragment{};    ///< kGraphFragment
};

/// CRC-32 (IEEE 802.3: reflected polynomial 0xEDB88320, initial value and final xor 0xFFFFFFFF;
/// drivers/io/crc32.hpp).
using io::crc32;

/// Writes an odometry datagram into `out` (kOdometryDatagramBytes); returns the bytes written.
std::size_t encode_odometry(const StampedPose& pose, std::uint32_t sequence,
                            std::span<std::byte, kOdometryDatagramBytes> out) noexcept;

/// Writes fragment `fragment_index` of a graph with `keyframes` (all of them) into `out` (at
/// least kMaxDatagramBytes); returns the bytes written. Fragments hold kMaxKeyframesPerFragment
/// keyframes each, the last the rest.
std::size_t encode_graph_fragment(std::uint64_t graph_version,
                                  std::span<const StampedPose> keyframes,
                                  std::uint16_t fragment_index, std::uint32_t sequence,
                                  std::span<std::byte> out) noexcept;

/// Fragments needed for `keyframe_count` keyframes (at least 1: an empty graph is one fragment).
std::size_t fragment_count(std::size_t keyframe_count) noexcept;

/// Parses and checks one datagram: size, magic, version, type, lengths, CRC, fragment
/// consistency. kParse naming the field, kUnsupported for another protocol version.
Result<Message> parse(std::span<const std::byte> datagram);

/// Keyframe `i` of a parsed fragment (i < keyframes_in_fragment).
StampedPose fragment_keyframe(const GraphFragment& fragment, std::size_t i) noexcept;

struct AssemblerCounters {
  std::uint64_t fragments = 0;
  std::uint64_t graphs = 0;           ///< complete updates handed out
  std::uint64_t abandoned = 0;        ///< incomplete when a newer version began
  std::uint64_t stale_fragments = 0;  ///< of a version older than the one being assembled
  std::uint64_t duplicate_fragments = 0;
  std::uint64_t inconsistent = 0;  ///< a fragment disagreeing with its version's earlier ones
  std::uint64_t too_large = 0;     ///< more keyframes than the capacity
};

/// Reassembles graph fragments into complete pose-graph updates. Storage for `max_keyframes`
/// keyframes is reserved at construction; add() does not allocate.
class PoseGraphAssembler {
 public:
  explicit PoseGraphAssembler(std::size_t max_keyframes);

  /// Adds one fragment. Returns true when it completed its graph: graph_version() and
  /// keyframes() then hold it until the next add().
  bool add(const GraphFragment& fragment);

  /// Whether add(fragment) would complete a graph (without adding it).
  [[nodiscard]] bool would_complete(const GraphFragment& fragment) const;

  [[nodiscard]] std::uint64_t graph_version() const { return version_; }
  [[nodiscard]] std::span<const StampedPose> keyframes() const {
    return {keyframes_.data(), total_};
  }
  [[nodiscard]] const AssemblerCounters& counters() const { return counters_; }

 private:
  void begin(const GraphFragment& fragment);

  std::vector<StampedPose> keyframes_;
  std::vector<std::uint8_t> have_;  ///< per fragment index: received
  bool assembling_ = false;
  bool completed_any_ = false;
  std::uint64_t version_ = 0;
  std::uint64_t last_completed_version_ = 0;
  std::uint32_t total_ = 0;
  std::uint16_t count_ = 0;
  std::uint32_t received_ = 0;
  AssemblerCounters counters_;
};

}  // namespace sylva::pose
