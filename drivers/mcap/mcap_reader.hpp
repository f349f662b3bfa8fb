// McapReader: a validating MCAP parser that streams records from a file or from a byte span.
//
// The parser never trusts a length: every record, string, map and array is checked against the
// bytes that remain, and CRCs (data section, summary, attachments, chunks) are verified whenever
// the file stores a non-zero one. Messages come out in file order, each with its Channel; Schema,
// Channel, Metadata and Attachment records met on the way are kept. Chunks with compression ""
// are read (zstd/lz4 chunks are reported as unsupported).
//
// A file whose tail is a valid Footer + magic is *complete*: its summary is loaded and checked up
// front (summary CRC, Summary Offset groups), and any inconsistency later is an error. A file
// without that tail is treated as a recording cut short (crash, power loss, copy in progress):
// every complete record before the break is read, and next_message() then returns false with
// end_state() == kTruncated and truncation() saying "truncated at byte N after M messages".
//
// Memory: a span source is parsed in place (nothing copied, no allocation per message). A file is
// read through a window of ReaderOptions::window_bytes (default 1 MiB) that grows only to hold the
// largest single record, so a recording of any length streams in bounded memory.
// Not thread-safe: one reader per thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/result.hpp"
#include "drivers/mcap/mcap_format.hpp"

namespace sylva::mcap {

struct ReaderOptions {
  std::size_t window_bytes = std::size_t{1} << 20;          ///< file read size (span: unused)
  std::uint64_t max_record_bytes = std::uint64_t{1} << 31;  ///< larger records are errors
  bool load_summary = true;  ///< read and check the summary of a complete file at open
};

struct FileHeader {
  std::string profile;
  std::string library;
};

struct SchemaInfo {
  std::uint16_t id = 0;
  std::string name;
  std::string encoding;
  std::vector<std::byte> data;
};

struct ChannelInfo {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
  KeyValues metadata;
};

/// One message; `data` points into the reader and is valid until the next call on it.
struct MessageView {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::span<const std::byte> data;
  const ChannelInfo* channel = nullptr;
  std::uint64_t file_offset = 0;  ///< of the Message record (or of its Chunk)
  std::uint64_t index = 0;        ///< 0-based position among the file's messages
  bool in_chunk = false;          ///< inside a Chunk: file_offset is the chunk's
};

struct MetadataRecord {
  std::string name;
  KeyValues values;
  std::uint64_t file_offset = 0;
};

struct AttachmentInfo {
  std::string name;
  std::string media_type;
  std::uint64_t log_time_ns = 0;
  std::uint64_t create_time_ns = 0;
  std::uint64_t data_size = 0;
  std::uint64_t file_offset = 0;
};

struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t attachment_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_ns = 0;
  std::uint64_t message_end_ns = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

struct SummaryOffset {
  std::uint8_t group_opcode = 0;
  std::uint64_t group_start = 0;
  std::uint64_t group_length = 0;
};

/// What the summary section of a complete file holds.
struct Summary {
  std::uint64_t summary_start = 0;
  std::uint64_t summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
  std::vector<SchemaInfo> schemas;
  std::vector<ChannelInfo> channels;
  std::optional<Statistics> statistics;
  std::vector<MetadataRecord> metadata_index;  ///< name and file_offset only
  std::vector<AttachmentInfo> attachment_index;
  std::vector<SummaryOffset> offsets;
  std::uint32_t chunk_index_count = 0;
};

enum class EndState : std::uint8_t {
  kReading,    ///< messages may remain
  kComplete,   ///< Data End, summary, Footer and closing magic all read and valid
  kTruncated,  ///< the file stops before its Footer; everything before the break was read
};

struct Truncation {
  std::uint64_t offset_bytes = 0;     ///< first byte not part of a complete record
  std::uint64_t messages_before = 0;  ///< messages read before the break
  std::string reason;                 ///< e.g. "Message record needs 1310 bytes, 200 remain"
  /// "truncated at byte N after M messages (reason)"
  [[nodiscard]] std::string describe() const;
};

class ByteSource;  // mcap_reader.cpp: a span or a windowed file

class McapReader {
 public:
  McapReader();
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  /// Opens `path`; checks the magic and the Header, and loads the summary of a complete file.
  Status open_file(const std::string& path, const ReaderOptions& options = {});
  /// Parses `bytes` in place (they must outlive the reader); `source_name` names it in errors.
  Status open_bytes(std::span<const std::byte> bytes, std::string source_name,
                    const ReaderOptions& options = {});

  /// The next message in file order: true and `out` filled, false at the end (see end_state()),
  /// or an Error for a corrupt file (bad CRC, length, field, unknown channel). An error is final:
  /// every later call returns it again.
  Result<bool> next_message(MessageView& out);

  [[nodiscard]] const FileHeader& header() const noexcept { return header_; }
  /// Whether the file ends in a valid Footer + magic (known at open).
  [[nodiscard]] bool has_footer() const noexcept { return complete_tail_; }
  /// The summary of a complete file, when it has one and ReaderOptions::load_summary is set.
  [[nodiscard]] const std::optional<Summary>& summary() const noexcept { return summary_; }
  [[nodiscard]] EndState end_state() const noexcept { return end_state_; }
  [[nodiscard]] const Truncation& truncation() const noexcept { return truncation_; }
  [[nodiscard]] std::uint64_t messages_read() const noexcept { return messages_read_; }
  [[nodiscard]] std::uint64_t file_size() const noexcept;
  [[nodiscard]] const std::string& source_name() const noexcept { return name_; }

  /// A channel seen so far in the data section, or nullptr.
  [[nodiscard]] const ChannelInfo* channel(std::uint16_t id) const;
  [[nodiscard]] const SchemaInfo* schema(std::uint16_t id) const;
  [[nodiscard]] const std::map<std::uint16_t, ChannelInfo>& channels() const noexcept {
    return channels_;
  }
  /// Metadata records met so far in the data section, in file order.
  [[nodiscard]] const std::vector<MetadataRecord>& metadata() const noexcept { return metadata_; }
  [[nodiscard]] const std::vector<AttachmentInfo>& attachments() const noexcept {
    return attachments_;
  }

  /// The Metadata record called `name`: through the summary's Metadata Index when there is one,
  /// else by a scan from the start (which does not move the message iteration, but invalidates
  /// the last MessageView's data). kNotFound when the file has none.
  Result<MetadataRecord> read_metadata(std::string_view name);

  /// Re-reads the unchunked Message record at `offset` (a MessageView::file_offset met before,
  /// so its channel is known) and reports it with `index`. For readers that reorder messages;
  /// the iteration of next_message() is not moved.
  Status read_message_at(std::uint64_t offset, std::uint64_t index, MessageView& out);
  /// Re-reads the first unchunked Message record at or after `offset` (the start of a record met
  /// before) and reports it with `index`; `offset` moves past it. Every other record is skipped
  /// unread, as an earlier pass read it (so nothing allocates). False at the Data End, the Footer
  /// or the end of the complete records; the iteration of next_message() is not moved.
  Result<bool> reread_next_message(std::uint64_t& offset, std::uint64_t index, MessageView& out);

  /// Bytes the reader currently holds for file data (window + chunk buffer): the memory bound.
  [[nodiscard]] std::size_t buffered_bytes() const noexcept;

 private:
  struct RawRecord {
    std::uint8_t opcode = 0;
    std::uint64_t offset = 0;  ///< of the opcode byte
    std::span<const std::byte> content;
    std::span<const std::byte> bytes;  ///< prefix + content
  };
  /// kEnd: no byte left; kIncomplete: a partial record (reason says which).
  enum class Fetch : std::uint8_t { kRecord, kEnd, kIncomplete };

  Status start(const ReaderOptions& options);
  Status load_summary(std::uint64_t footer_offset);
  Status check_group(const SummaryOffset& group, std::uint64_t summary_start,
                     std::uint64_t summary_end);
  Result<bool> finish_at_footer(const RawRecord& record);
  Result<Fetch> fetch(std::uint64_t offset, RawRecord& out, std::string& reason);
  Status handle_definition(const RawRecord& record, bool in_chunk);
  Status enter_chunk(const RawRecord& record);
  Result<bool> next_in_chunk(MessageView& out);
  Result<bool> scan_next(MessageView& out);
  Status decode_message(const RawRecord& record, std::uint64_t report_offset, MessageView& out);
  /// decode_message() of a record met before: reported with `index`, not counted again.
  Status redecode_message(const RawRecord& record, std::uint64_t index, MessageView& out);
  void mark_truncated(std::uint64_t offset, std::string reason);
  Error error_at(std::uint64_t offset, const std::string& what) const;

  std::unique_ptr<ByteSource> source_;
  std::string name_;
  ReaderOptions options_{};
  FileHeader header_;
  bool complete_tail_ = false;
  std::uint64_t footer_offset_ = 0;
  std::optional<Summary> summary_;

  std::uint64_t cursor_ = 0;
  bool data_end_seen_ = false;
  std::uint32_t data_crc_ = kCrcInit;
  EndState end_state_ = EndState::kReading;
  Truncation truncation_;
  std::uint64_t messages_read_ = 0;
  std::optional<Error> failure_;  ///< the first error of next_message(), kept

  std::vector<std::byte> chunk_records_;
  std::size_t chunk_cursor_ = 0;
  bool in_chunk_ = false;
  std::uint64_t chunk_offset_ = 0;

  std::map<std::uint16_t, SchemaInfo> schemas_;
  std::map<std::uint16_t, ChannelInfo> channels_;
  std::vector<MetadataRecord> metadata_;
  std::vector<AttachmentInfo> attachments_;
};

}  // namespace sylva::mcap
