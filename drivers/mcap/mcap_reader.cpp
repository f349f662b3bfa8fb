// McapReader: byte sources (span, windowed file), field decoding, and the record scan with its
// checks (magic, lengths, CRCs, summary groups) and truncation handling.
#include "drivers/mcap/mcap_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

namespace sylva::mcap {

// Random access to the file's bytes. read() returns a view valid until the next read().
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  [[nodiscard]] virtual std::uint64_t size() const noexcept = 0;
  /// [offset, offset + length): the caller has checked it lies within size().
  virtual Result<std::span<const std::byte>> read(std::uint64_t offset, std::size_t length) = 0;
  [[nodiscard]] virtual std::size_t buffered_bytes() const noexcept = 0;
};

namespace {

class SpanSource final : public ByteSource {
 public:
  explicit SpanSource(std::span<const std::byte> bytes) : bytes_(bytes) {}
  std::uint64_t size() const noexcept override { return bytes_.size(); }
  Result<std::span<const std::byte>> read(std::uint64_t offset, std::size_t length) override {
    return bytes_.subspan(static_cast<std::size_t>(offset), length);
  }
  std::size_t buffered_bytes() const noexcept override { return 0; }

 private:
  std::span<const std::byte> bytes_;
};

// Reads the file in windows of window_bytes with pread(); a record larger than the window grows
// it to that record's size (bounded by ReaderOptions::max_record_bytes).
class FileSource final : public ByteSource {
 public:
  FileSource(int fd, std::uint64_t size, std::size_t window_bytes, std::string name)
      : fd_(fd), size_(size), window_bytes_(window_bytes), name_(std::move(name)) {
    window_.resize(window_bytes_);
  }
  ~FileSource() override { ::close(fd_); }
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;

  std::uint64_t size() const noexcept override { return size_; }
  std::size_t buffered_bytes() const noexcept override { return window_.size(); }

  Result<std::span<const std::byte>> read(std::uint64_t offset, std::size_t length) override {
    if (offset >= window_start_ && offset + length <= window_start_ + window_used_) {
      return std::span<const std::byte>(window_).subspan(
          static_cast<std::size_t>(offset - window_start_), length);
    }
    const std::size_t want = static_cast<std::size_t>(
        std::min<std::uint64_t>(std::max(length, window_bytes_), size_ - offset));
    if (window_.size() < want) window_.resize(want);
    std::size_t got = 0;
    while (got < want) {
      const ssize_t n =
          ::pread(fd_, window_.data() + got, want - got, static_cast<off_t>(offset + got));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        window_used_ = 0;
        return fail(ErrorCode::kIo, name_ + ": read failed at byte " +
                                        std::to_string(offset + got) + ": " +
                                        (n < 0 ? std::strerror(errno) : "file shrank"));
      }
      got += static_cast<std::size_t>(n);
    }
    window_start_ = offset;
    window_used_ = got;
    return std::span<const std::byte>(window_).subspan(0, length);
  }

 private:
  int fd_;
  std::uint64_t size_;
  std::size_t window_bytes_;
  std::string name_;
  std::vector<std::byte> window_;
  std::uint64_t window_start_ = 0;
  std::size_t window_used_ = 0;
};

// Sequential little-endian field decoding over one record's content. The first field that does
// not fit marks the reader failed; later reads are no-ops, so callers check ok() once.
class FieldReader {
 public:
  explicit FieldReader(std::span<const std::byte> bytes) : bytes_(bytes) {}
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  [[nodiscard]] std::size_t position() const noexcept { return pos_; }
  [[nodiscard]] std::size_t remaining() const noexcept { return bytes_.size() - pos_; }

  std::span<const std::byte> take(std::size_t n) {
    if (!ok_ || n > remaining()) {
      ok_ = false;
      return {};
    }
    auto out = bytes_.subspan(pos_, n);
    pos_ += n;
    return out;
  }
  std::uint8_t u8() {
    auto b = take(1);
    return ok_ ? static_cast<std::uint8_t>(b[0]) : 0;
  }
  std::uint16_t u16() {
    auto b = take(2);
    return ok_ ? load_u16(b.data()) : 0;
  }
  std::uint32_t u32() {
    auto b = take(4);
    return ok_ ? load_u32(b.data()) : 0;
  }
  std::uint64_t u64() {
    auto b = take(8);
    return ok_ ? load_u64(b.data()) : 0;
  }
  std::string str() {
    const std::uint32_t n = u32();
    auto b = take(n);
    return ok_ ? std::string(reinterpret_cast<const char*>(b.data()), b.size()) : std::string();
  }
  std::span<const std::byte> bytes32() { return take(u32()); }
  std::span<const std::byte> bytes64() {
    const std::uint64_t n = u64();
    if (n > remaining()) {
      ok_ = false;
      return {};
    }
    return take(static_cast<std::size_t>(n));
  }
  KeyValues string_map() {
    KeyValues out;
    FieldReader inner(take(u32()));
    while (ok_ && inner.ok() && inner.remaining() > 0) {
      std::string key = inner.str();
      std::string value = inner.str();
      if (inner.ok()) out.insert_or_assign(std::move(key), std::move(value));
    }
    if (!inner.ok()) ok_ = false;
    return out;
  }
  std::map<std::uint16_t, std::uint64_t> u16_u64_map() {
    std::map<std::uint16_t, std::uint64_t> out;
    FieldReader inner(take(u32()));
    while (ok_ && inner.ok() && inner.remaining() > 0) {
      const std::uint16_t key = inner.u16();
      const std::uint64_t value = inner.u64();
      if (inner.ok()) out[key] = value;
    }
    if (!inner.ok()) ok_ = false;
    return out;
  }

 private:
  std::span<const std::byte> bytes_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

std::string hex_bytes(std::span<const std::byte> bytes) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const std::byte b : bytes) {
    if (!out.empty()) out += ' ';
    out += kHex[static_cast<unsigned>(b) >> 4];
    out += kHex[static_cast<unsigned>(b) & 0xFu];
  }
  return out;
}

std::string hex32(std::uint32_t v) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = "0x";
  for (int shift = 28; shift >= 0; shift -= 4) out += kHex[(v >> shift) & 0xFu];
  return out;
}

std::string record_name(std::uint8_t opcode) {
  std::string_view name = opcode_name(opcode);
  if (name == "unknown record") return "record with opcode " + hex32(opcode).substr(8);
  return std::string(name) + " record";
}

}  // namespace

std::string Truncation::describe() const {
  return "truncated at byte " + std::to_string(offset_bytes) + " after " +
         std::to_string(messages_before) + " messages (" + reason + ")";
}

McapReader::McapReader() = default;
McapReader::~McapReader() = default;

std::uint64_t McapReader::file_size() const noexcept { return source_ ? source_->size() : 0; }

std::size_t McapReader::buffered_bytes() const noexcept {
  return (source_ ? source_->buffered_bytes() : 0) + chunk_records_.capacity();
}

const ChannelInfo* McapReader::channel(std::uint16_t id) const {
  const auto it = channels_.find(id);
  return it == channels_.end() ? nullptr : &it->second;
}

const SchemaInfo* McapReader::schema(std::uint16_t id) const {
  const auto it = schemas_.find(id);
  return it == schemas_.end() ? nullptr : &it->second;
}

Error McapReader::error_at(std::uint64_t offset, const std::string& what) const {
  return fail(ErrorCode::kParse, name_ + ": byte " + std::to_string(offset) + ": " + what);
}

Status McapReader::open_file(const std::string& path, const ReaderOptions& options) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return fail(errno == ENOENT ? ErrorCode::kNotFound : ErrorCode::kIo,
                path + ": cannot open: " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return fail(ErrorCode::kIo, path + ": not a regular file");
  }
  name_ = path;
  source_ = std::make_unique<FileSource>(fd, static_cast<std::uint64_t>(st.st_size),
                                         std::max<std::size_t>(options.window_bytes, 64), path);
  return start(options);
}

Status McapReader::open_bytes(std::span<const std::byte> bytes, std::string source_name,
                              const ReaderOptions& options) {
  name_ = std::move(source_name);
  source_ = std::make_unique<SpanSource>(bytes);
  return start(options);
}

void McapReader::mark_truncated(std::uint64_t offset, std::string reason) {
  end_state_ = EndState::kTruncated;
  truncation_ = Truncation{offset, messages_read_, std::move(reason)};
}

Status McapReader::start(const ReaderOptions& options) {
  options_ = options;
  const std::uint64_t size = source_->size();
  const std::size_t head = static_cast<std::size_t>(std::min<std::uint64_t>(size, kMagic.size()));
  auto magic = source_->read(0, head);
  if (!magic) return std::move(magic).error();
  if (!std::equal(magic->begin(), magic->end(), kMagic.begin())) {
    return error_at(0, "not an MCAP file: expected magic " + hex_bytes(kMagic) + ", found " +
                           hex_bytes(*magic));
  }
  if (size < kMagic.size()) {  // a recording cut within its magic: nothing to read, not corrupt
    mark_truncated(size, "file ends inside the leading magic");
    return ok_status();
  }
  data_crc_ = crc32_update(kCrcInit, *magic);

  // A complete file ends in Footer (opcode, length 20, 20 bytes) and the magic.
  constexpr std::uint64_t kTail = kRecordPrefixBytes + kFooterContentBytes + kMagic.size();
  if (size >= kMagic.size() + kTail) {
    auto tail = source_->read(size - kTail, static_cast<std::size_t>(kTail));
    if (!tail) return std::move(tail).error();
    const std::byte* t = tail->data();
    complete_tail_ =
        static_cast<std::uint8_t>(t[0]) == static_cast<std::uint8_t>(Opcode::kFooter) &&
        load_u64(t + 1) == kFooterContentBytes &&
        std::equal(kMagic.begin(), kMagic.end(), t + kTail - kMagic.size());
    footer_offset_ = size - kTail;
  }

  RawRecord record;
  std::string reason;
  auto fetched = fetch(kMagic.size(), record, reason);
  if (!fetched) return std::move(fetched).error();
  if (*fetched != Fetch::kRecord) {
    mark_truncated(kMagic.size(), *fetched == Fetch::kEnd ? "file ends after the magic" : reason);
    return ok_status();
  }
  if (record.opcode != static_cast<std::uint8_t>(Opcode::kHeader)) {
    return error_at(kMagic.size(), "expected the Header record after the magic, found a " +
                                       record_name(record.opcode));
  }
  FieldReader fields(record.content);
  header_.profile = fields.str();
  header_.library = fields.str();
  if (!fields.ok()) return error_at(record.offset, "Header record too short for its fields");
  data_crc_ = crc32_update(data_crc_, record.bytes);
  cursor_ = record.offset + record.bytes.size();

  if (complete_tail_ && options_.load_summary) return load_summary(footer_offset_);
  return ok_status();
}

Result<McapReader::Fetch> McapReader::fetch(std::uint64_t offset, RawRecord& out,
                                            std::string& reason) {
  const std::uint64_t size = source_->size();
  if (offset >= size) return Fetch::kEnd;
  const std::uint64_t remaining = size - offset;
  if (remaining < kRecordPrefixBytes) {
    if (complete_tail_) return error_at(offset, "record prefix cut by the end of the file");
    reason = "record prefix needs 9 bytes, " + std::to_string(remaining) + " remain";
    return Fetch::kIncomplete;
  }
  auto prefix = source_->read(offset, kRecordPrefixBytes);
  if (!prefix) return std::move(prefix).error();
  const std::uint8_t opcode = static_cast<std::uint8_t>((*prefix)[0]);
  const std::uint64_t length = load_u64(prefix->data() + 1);
  if (opcode == 0) return error_at(offset, "invalid opcode 0x00");
  if (length > remaining - kRecordPrefixBytes) {
    std::string what = record_name(opcode) + " needs " + std::to_string(length) +
                       " content bytes, " + std::to_string(remaining - kRecordPrefixBytes) +
                       " remain";
    if (complete_tail_ || length > options_.max_record_bytes) return error_at(offset, what);
    reason = std::move(what);
    return Fetch::kIncomplete;
  }
  if (length > options_.max_record_bytes) {
    return error_at(offset, record_name(opcode) + " of " + std::to_string(length) +
                                " bytes exceeds the reader's limit");
  }
  auto whole = source_->read(offset, static_cast<std::size_t>(kRecordPrefixBytes + length));
  if (!whole) return std::move(whole).error();
  out.opcode = opcode;
  out.offset = offset;
  out.bytes = *whole;
  out.content = whole->subspan(kRecordPrefixBytes);
  return Fetch::kRecord;
}

Status McapReader::load_summary(std::uint64_t footer_offset) {
  auto footer = source_->read(footer_offset + kRecordPrefixBytes, kFooterContentBytes);
  if (!footer) return std::move(footer).error();
  Summary summary;
  summary.summary_start = load_u64(footer->data());
  summary.summary_offset_start = load_u64(footer->data() + 8);
  summary.summary_crc = load_u32(footer->data() + 16);
  if (summary.summary_start == 0) {
    if (summary.summary_offset_start != 0) {
      return error_at(footer_offset, "Footer has summary_offset_start but no summary_start");
    }
    return ok_status();  // a valid file without a summary
  }
  if (summary.summary_start < cursor_ || summary.summary_start > footer_offset) {
    return error_at(footer_offset, "Footer summary_start " + std::to_string(summary.summary_start) +
                                       " is outside the file's records");
  }
  if (summary.summary_offset_start != 0 && (summary.summary_offset_start < summary.summary_start ||
                                            summary.summary_offset_start > footer_offset)) {
    return error_at(footer_offset, "Footer summary_offset_start " +
                                       std::to_string(summary.summary_offset_start) +
                                       " is outside the summary");
  }
  if (summary.summary_crc != 0) {
    // From summary_start through the Footer's summary_offset_start field, read piecewise.
    const std::uint64_t end = footer_offset + kRecordPrefixBytes + 16;
    std::uint32_t crc = kCrcInit;
    for (std::uint64_t at = summary.summary_start; at < end;) {
      const std::size_t n =
          static_cast<std::size_t>(std::min<std::uint64_t>(end - at, options_.window_bytes));
      auto piece = source_->read(at, n);
      if (!piece) return std::move(piece).error();
      crc = crc32_update(crc, *piece);
      at += n;
    }
    if (crc32_final(crc) != summary.summary_crc) {
      return error_at(footer_offset, "summary CRC mismatch: Footer says " +
                                         hex32(summary.summary_crc) + ", computed " +
                                         hex32(crc32_final(crc)));
    }
  }
  const std::uint64_t summary_end =
      summary.summary_offset_start != 0 ? summary.summary_offset_start : footer_offset;
  RawRecord record;
  std::string reason;
  for (std::uint64_t at = summary.summary_start; at < summary_end;) {
    auto fetched = fetch(at, record, reason);
    if (!fetched) return std::move(fetched).error();
    if (*fetched != Fetch::kRecord || at + record.bytes.size() > summary_end) {
      return error_at(at, "summary record runs past the summary section");
    }
    FieldReader f(record.content);
    switch (static_cast<Opcode>(record.opcode)) {
      case Opcode::kSchema: {
        SchemaInfo s;
        s.id = f.u16();
        s.name = f.str();
        s.encoding = f.str();
        auto data = f.bytes32();
        s.data.assign(data.begin(), data.end());
        summary.schemas.push_back(std::move(s));
        break;
      }
      case Opcode::kChannel: {
        ChannelInfo c;
        c.id = f.u16();
        c.schema_id = f.u16();
        c.topic = f.str();
        c.message_encoding = f.str();
        c.metadata = f.string_map();
        summary.channels.push_back(std::move(c));
        break;
      }
      case Opcode::kStatistics: {
        Statistics s;
        s.message_count = f.u64();
        s.schema_count = f.u16();
        s.channel_count = f.u32();
        s.attachment_count = f.u32();
        s.metadata_count = f.u32();
        s.chunk_count = f.u32();
        s.message_start_ns = f.u64();
        s.message_end_ns = f.u64();
        s.channel_message_counts = f.u16_u64_map();
        summary.statistics = std::move(s);
        break;
      }
      case Opcode::kMetadataIndex: {
        MetadataRecord m;
        m.file_offset = f.u64();
        (void)f.u64();  // length: the record's own prefix says it again
        m.name = f.str();
        summary.metadata_index.push_back(std::move(m));
        break;
      }
      case Opcode::kAttachmentIndex: {
        AttachmentInfo a;
        a.file_offset = f.u64();
        (void)f.u64();
        a.log_time_ns = f.u64();
        a.create_time_ns = f.u64();
        a.data_size = f.u64();
        a.name = f.str();
        a.media_type = f.str();
        summary.attachment_index.push_back(std::move(a));
        break;
      }
      case Opcode::kChunkIndex:
        ++summary.chunk_index_count;
        break;
      default:
        break;  // records unknown to this reader are skipped, as the spec asks
    }
    if (!f.ok()) return error_at(at, "summary " + record_name(record.opcode) + " too short");
    at += record.bytes.size();
  }
  if (summary.summary_offset_start != 0) {
    for (std::uint64_t at = summary.summary_offset_start; at < footer_offset;) {
      auto fetched = fetch(at, record, reason);
      if (!fetched) return std::move(fetched).error();
      if (*fetched != Fetch::kRecord ||
          record.opcode != static_cast<std::uint8_t>(Opcode::kSummaryOffset)) {
        return error_at(at, "expected a Summary Offset record before the Footer");
      }
      FieldReader f(record.content);
      SummaryOffset group;
      group.group_opcode = f.u8();
      group.group_start = f.u64();
      group.group_length = f.u64();
      if (!f.ok()) return error_at(at, "Summary Offset record too short");
      summary.offsets.push_back(group);
      at += record.bytes.size();
    }
    for (const SummaryOffset& group : summary.offsets) {
      if (Status s = check_group(group, summary.summary_start, summary_end); !s) return s;
    }
  }
  summary_ = std::move(summary);
  return ok_status();
}

Status McapReader::check_group(const SummaryOffset& group, std::uint64_t summary_start,
                               std::uint64_t summary_end) {
  const std::uint64_t end = group.group_start + group.group_length;
  if (group.group_start < summary_start || end > summary_end || end < group.group_start) {
    return error_at(group.group_start, "Summary Offset group for " +
                                           record_name(group.group_opcode) +
                                           " lies outside the summary section");
  }
  RawRecord record;
  std::string reason;
  std::uint64_t at = group.group_start;
  while (at < end) {
    auto fetched = fetch(at, record, reason);
    if (!fetched) return std::move(fetched).error();
    if (*fetched != Fetch::kRecord || record.opcode != group.group_opcode) {
      return error_at(at, "Summary Offset group for " + record_name(group.group_opcode) +
                              " holds a " + record_name(record.opcode));
    }
    at += record.bytes.size();
  }
  if (at != end) {
    return error_at(group.group_start, "Summary Offset group length ends inside a record");
  }
  return ok_status();
}

Result<bool> McapReader::next_message(MessageView& out) {
  if (!source_) return fail(ErrorCode::kInvalidArgument, "MCAP reader: no file is open");
  if (failure_) return *failure_;
  auto got = scan_next(out);
  if (!got) failure_ = got.error();
  return got;
}

Result<bool> McapReader::scan_next(MessageView& out) {
  if (in_chunk_) {
    auto got = next_in_chunk(out);
    if (!got || *got) return got;
  }
  RawRecord record;
  std::string reason;
  while (end_state_ == EndState::kReading) {
    auto fetched = fetch(cursor_, record, reason);
    if (!fetched) return std::move(fetched).error();
    if (*fetched == Fetch::kEnd) {
      mark_truncated(cursor_, data_end_seen_
                                  ? "file ends after Data End, before the Footer"
                                  : "file ends after a complete record, before Data End");
      return false;
    }
    if (*fetched == Fetch::kIncomplete) {
      mark_truncated(cursor_, reason);
      return false;
    }
    cursor_ += record.bytes.size();
    const auto opcode = static_cast<Opcode>(record.opcode);
    if (opcode == Opcode::kFooter) return finish_at_footer(record);
    if (data_end_seen_) continue;  // summary records: checked at open for a complete file
    if (opcode == Opcode::kDataEnd) {
      FieldReader f(record.content);
      const std::uint32_t stored = f.u32();
      if (!f.ok()) return error_at(record.offset, "Data End record too short");
      const std::uint32_t computed = crc32_final(data_crc_);
      if (stored != 0 && stored != computed) {
        return error_at(record.offset, "data section CRC mismatch: Data End says " + hex32(stored) +
                                           ", computed " + hex32(computed));
      }
      data_end_seen_ = true;
      continue;
    }
    data_crc_ = crc32_update(data_crc_, record.bytes);
    switch (opcode) {
      case Opcode::kMessage:
        if (Status s = decode_message(record, record.offset, out); !s) return std::move(s).error();
        return true;
      case Opcode::kChunk: {
        if (Status s = enter_chunk(record); !s) return std::move(s).error();
        auto got = next_in_chunk(out);
        if (!got || *got) return got;
        break;
      }
      case Opcode::kHeader:
        return error_at(record.offset, "a second Header record");
      case Opcode::kSchema:
      case Opcode::kChannel:
      case Opcode::kMetadata:
      case Opcode::kAttachment:
        if (Status s = handle_definition(record, false); !s) return std::move(s).error();
        break;
      default:
        break;  // Message Index and records unknown to this reader: skipped, as the spec asks
    }
  }
  return false;
}

Result<bool> McapReader::finish_at_footer(const RawRecord& record) {
  if (record.content.size() < kFooterContentBytes) {
    return error_at(record.offset, "Footer record too short");
  }
  const std::uint64_t size = source_->size();
  const std::uint64_t left = size - cursor_;
  if (left < kMagic.size()) {
    if (complete_tail_) return error_at(cursor_, "closing magic cut by the end of the file");
    mark_truncated(record.offset, "closing magic missing after the Footer");
    return false;
  }
  auto magic = source_->read(cursor_, kMagic.size());
  if (!magic) return std::move(magic).error();
  if (!std::equal(kMagic.begin(), kMagic.end(), magic->begin())) {
    return error_at(cursor_,
                    "expected the closing magic after the Footer, found " + hex_bytes(*magic));
  }
  if (left != kMagic.size()) {
    return error_at(cursor_ + kMagic.size(),
                    std::to_string(left - kMagic.size()) + " bytes after the closing magic");
  }
  if (summary_ && summary_->statistics && summary_->statistics->message_count != messages_read_) {
    return error_at(record.offset,
                    "Statistics say " + std::to_string(summary_->statistics->message_count) +
                        " messages, the data section holds " + std::to_string(messages_read_));
  }
  end_state_ = EndState::kComplete;
  return false;
}

Status McapReader::decode_message(const RawRecord& record, std::uint64_t report_offset,
                                  MessageView& out) {
  if (record.content.size() < kMessageHeaderBytes) {
    return error_at(report_offset, "Message record of " + std::to_string(record.content.size()) +
                                       " bytes, shorter than its 22-byte header");
  }
  const std::byte* p = record.content.data();
  const std::uint16_t channel_id = load_u16(p);
  const auto it = channels_.find(channel_id);
  if (it == channels_.end()) {
    return error_at(report_offset, "Message on channel " + std::to_string(channel_id) +
                                       " before any Channel record with that id");
  }
  out.channel_id = channel_id;
  out.sequence = load_u32(p + 2);
  out.log_time_ns = load_u64(p + 6);
  out.publish_time_ns = load_u64(p + 14);
  out.data = record.content.subspan(kMessageHeaderBytes);
  out.channel = &it->second;
  out.file_offset = report_offset;
  out.index = messages_read_++;
  out.in_chunk = false;
  return ok_status();
}

Status McapReader::handle_definition(const RawRecord& record, bool in_chunk) {
  FieldReader f(record.content);
  switch (static_cast<Opcode>(record.opcode)) {
    case Opcode::kSchema: {
      SchemaInfo s;
      s.id = f.u16();
      s.name = f.str();
      s.encoding = f.str();
      auto data = f.bytes32();
      if (!f.ok()) break;
      s.data.assign(data.begin(), data.end());
      if (s.id != 0) schemas_.try_emplace(s.id, std::move(s));  // id 0 is invalid: ignored
      return ok_status();
    }
    case Opcode::kChannel: {
      ChannelInfo c;
      c.id = f.u16();
      c.schema_id = f.u16();
      c.topic = f.str();
      c.message_encoding = f.str();
      c.metadata = f.string_map();
      if (!f.ok()) break;
      if (c.schema_id != 0 && schemas_.find(c.schema_id) == schemas_.end()) {
        return error_at(record.offset, "Channel '" + c.topic + "' refers to schema " +
                                           std::to_string(c.schema_id) +
                                           " before any Schema record with that id");
      }
      channels_.try_emplace(c.id, std::move(c));
      return ok_status();
    }
    case Opcode::kMetadata: {
      if (in_chunk) break;
      MetadataRecord m;
      m.name = f.str();
      m.values = f.string_map();
      m.file_offset = record.offset;
      if (!f.ok()) break;
      metadata_.push_back(std::move(m));
      return ok_status();
    }
    case Opcode::kAttachment: {
      if (in_chunk) break;
      AttachmentInfo a;
      a.log_time_ns = f.u64();
      a.create_time_ns = f.u64();
      a.name = f.str();
      a.media_type = f.str();
      a.data_size = f.bytes64().size();
      const std::size_t crc_at = f.position();
      const std::uint32_t stored = f.u32();
      if (!f.ok()) break;
      const std::uint32_t computed = crc32(record.content.first(crc_at));
      if (stored != 0 && stored != computed) {
        return error_at(record.offset, "Attachment '" + a.name + "' CRC mismatch: record says " +
                                           hex32(stored) + ", computed " + hex32(computed));
      }
      a.file_offset = record.offset;
      attachments_.push_back(std::move(a));
      return ok_status();
    }
    default:
      break;
  }
  if (in_chunk && f.ok()) {
    return error_at(chunk_offset_, "Chunk holds a " + record_name(record.opcode) +
                                       " (only Schema, Channel and Message may)");
  }
  return error_at(in_chunk ? chunk_offset_ : record.offset,
                  record_name(record.opcode) + " too short for its fields");
}

Status McapReader::enter_chunk(const RawRecord& record) {
  FieldReader f(record.content);
  (void)f.u64();  // message_start_time
  (void)f.u64();  // message_end_time
  const std::uint64_t uncompressed_size = f.u64();
  const std::uint32_t uncompressed_crc = f.u32();
  const std::string compression = f.str();
  const auto records = f.bytes64();
  if (!f.ok()) return error_at(record.offset, "Chunk record too short for its fields");
  if (!compression.empty()) {
    return fail(ErrorCode::kUnsupported, name_ + ": byte " + std::to_string(record.offset) +
                                             ": Chunk compressed with '" + compression +
                                             "'; this build reads only uncompressed chunks");
  }
  if (records.size() != uncompressed_size) {
    return error_at(record.offset, "Chunk uncompressed_size " + std::to_string(uncompressed_size) +
                                       " differs from its " + std::to_string(records.size()) +
                                       " record bytes");
  }
  if (uncompressed_crc != 0 && crc32(records) != uncompressed_crc) {
    return error_at(record.offset, "Chunk CRC mismatch: record says " + hex32(uncompressed_crc) +
                                       ", computed " + hex32(crc32(records)));
  }
  // Copied: the file window moves on while the chunk's messages are handed out.
  chunk_records_.assign(records.begin(), records.end());
  chunk_cursor_ = 0;
  chunk_offset_ = record.offset;
  in_chunk_ = true;
  return ok_status();
}

Result<bool> McapReader::next_in_chunk(MessageView& out) {
  const std::span<const std::byte> all(chunk_records_);
  while (chunk_cursor_ < all.size()) {
    const std::size_t left = all.size() - chunk_cursor_;
    if (left < kRecordPrefixBytes) return error_at(chunk_offset_, "Chunk ends inside a record");
    const std::uint8_t opcode = static_cast<std::uint8_t>(all[chunk_cursor_]);
    const std::uint64_t length = load_u64(all.data() + chunk_cursor_ + 1);
    if (opcode == 0 || length > left - kRecordPrefixBytes) {
      return error_at(chunk_offset_, "Chunk holds a malformed record at chunk byte " +
                                         std::to_string(chunk_cursor_));
    }
    RawRecord inner;
    inner.opcode = opcode;
    inner.offset = chunk_offset_;
    inner.bytes = all.subspan(chunk_cursor_, kRecordPrefixBytes + static_cast<std::size_t>(length));
    inner.content = inner.bytes.subspan(kRecordPrefixBytes);
    chunk_cursor_ += inner.bytes.size();
    if (opcode == static_cast<std::uint8_t>(Opcode::kMessage)) {
      if (Status s = decode_message(inner, chunk_offset_, out); !s) return std::move(s).error();
      out.in_chunk = true;
      return true;
    }
    if (Status s = handle_definition(inner, true); !s) return std::move(s).error();
  }
  in_chunk_ = false;
  return false;
}

Result<MetadataRecord> McapReader::read_metadata(std::string_view name) {
  if (!source_) return fail(ErrorCode::kInvalidArgument, "MCAP reader: no file is open");
  for (const MetadataRecord& m : metadata_) {
    if (m.name == name) return m;
  }
  RawRecord record;
  std::string reason;
  auto parse_at = [&](std::uint64_t offset) -> Result<MetadataRecord> {
    auto fetched = fetch(offset, record, reason);
    if (!fetched) return std::move(fetched).error();
    if (*fetched != Fetch::kRecord ||
        record.opcode != static_cast<std::uint8_t>(Opcode::kMetadata)) {
      return error_at(offset, "Metadata Index points at no Metadata record");
    }
    FieldReader f(record.content);
    MetadataRecord m;
    m.name = f.str();
    m.values = f.string_map();
    m.file_offset = offset;
    if (!f.ok()) return error_at(offset, "Metadata record too short for its fields");
    return m;
  };
  if (summary_ && !summary_->metadata_index.empty()) {
    for (const MetadataRecord& entry : summary_->metadata_index) {
      if (entry.name == name) return parse_at(entry.file_offset);
    }
    return fail(ErrorCode::kNotFound, name_ + ": no metadata record '" + std::string(name) + "'");
  }
  // No index (truncated file, or a writer without summary): scan the data section.
  for (std::uint64_t at = kMagic.size(); at < source_->size();) {
    auto fetched = fetch(at, record, reason);
    if (!fetched) return std::move(fetched).error();
    if (*fetched != Fetch::kRecord) break;
    const std::uint64_t next = at + record.bytes.size();
    if (record.opcode == static_cast<std::uint8_t>(Opcode::kDataEnd)) break;
    if (record.opcode == static_cast<std::uint8_t>(Opcode::kMetadata)) {
      auto m = parse_at(at);
      if (!m) return m;
      if (m->name == name) return m;
    }
    at = next;
  }
  return fail(ErrorCode::kNotFound, name_ + ": no metadata record '" + std::string(name) + "'");
}

Status McapReader::read_message_at(std::uint64_t offset, std::uint64_t index, MessageView& out) {
  if (!source_) return fail(ErrorCode::kInvalidArgument, "MCAP reader: no file is open");
  RawRecord record;
  std::string reason;
  auto fetched = fetch(offset, record, reason);
  if (!fetched) return std::move(fetched).error();
  if (*fetched != Fetch::kRecord || record.opcode != static_cast<std::uint8_t>(Opcode::kMessage)) {
    return error_at(offset, "no complete Message record here");
  }
  return redecode_message(record, index, out);
}

Status McapReader::redecode_message(const RawRecord& record, std::uint64_t index,
                                    MessageView& out) {
  const std::uint64_t read_so_far = messages_read_;
  Status decoded = decode_message(record, record.offset, out);
  messages_read_ = read_so_far;  // a re-read is not a new message
  out.index = index;
  return decoded;
}

Result<bool> McapReader::reread_next_message(std::uint64_t& offset, std::uint64_t index,
                                             MessageView& out) {
  if (!source_) return fail(ErrorCode::kInvalidArgument, "MCAP reader: no file is open");
  RawRecord record;
  std::string reason;
  while (true) {
    auto fetched = fetch(offset, record, reason);
    if (!fetched) return std::move(fetched).error();
    if (*fetched != Fetch::kRecord) return false;
    offset += record.bytes.size();
    const auto opcode = static_cast<Opcode>(record.opcode);
    if (opcode == Opcode::kDataEnd || opcode == Opcode::kFooter) return false;
    if (opcode != Opcode::kMessage) continue;
    if (Status s = redecode_message(record, index, out); !s) return std::move(s).error();
    return true;
  }
}

}  // namespace sylva::mcap
