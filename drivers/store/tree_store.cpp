// TreeStore on SQLite (see tree_store.hpp). Each payload is one row: its stamp, a CRC-32 and one
// little-endian blob (layout: encode_payload below), written in one transaction.
#include "drivers/store/tree_store.hpp"

#include <sqlite3.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <type_traits>

namespace sylva::store {
namespace {

// Version 2 added the terrain's ground support after its heights; version 1 blobs still read.
constexpr std::uint32_t kBlobVersion = 2;

class Writer {
 public:
  template <typename T>
  void put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::byte*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void put_points(std::span<const Point3f> points) {
    put(static_cast<std::uint32_t>(points.size()));
    for (const Point3f& p : points) {
      put(p.x_m);
      put(p.y_m);
      put(p.z_m);
    }
  }
  void put_pose(const Pose& p) {
    put(p.translation_m.x_m);
    put(p.translation_m.y_m);
    put(p.translation_m.z_m);
    put(p.rotation.w);
    put(p.rotation.x);
    put(p.rotation.y);
    put(p.rotation.z);
  }
  std::vector<std::byte>& bytes() { return bytes_; }

 private:
  std::vector<std::byte> bytes_;
};

class Reader {
 public:
  explicit Reader(std::span<const std::byte> bytes) : bytes_(bytes) {}
  template <typename T>
  bool get(T& v) {
    if (at_ + sizeof(T) > bytes_.size()) return false;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  bool get_points(std::vector<Point3f>& out) {
    std::uint32_t n = 0;
    if (!get(n) || (bytes_.size() - at_) / 12 < n) return false;
    out.resize(n);
    for (Point3f& p : out) {
      if (!get(p.x_m) || !get(p.y_m) || !get(p.z_m)) return false;
    }
    return true;
  }
  bool get_pose(Pose& p) {
    return get(p.translation_m.x_m) && get(p.translation_m.y_m) && get(p.translation_m.z_m) &&
           get(p.rotation.w) && get(p.rotation.x) && get(p.rotation.y) && get(p.rotation.z);
  }
  [[nodiscard]] bool at_end() const { return at_ == bytes_.size(); }
  [[nodiscard]] std::size_t remaining() const { return bytes_.size() - at_; }

 private:
  std::span<const std::byte> bytes_;
  std::size_t at_ = 0;
};

std::vector<std::byte> encode_payload(const PayloadRecord& r) {
  Writer w;
  w.put(kBlobVersion);
  w.put(r.stamp_ns);
  w.put_pose(r.map_from_sensor);
  w.put_points(r.path_sensor);
  w.put(r.terrain.origin_x_m);
  w.put(r.terrain.origin_y_m);
  w.put(r.terrain.resolution_m);
  w.put(r.terrain.nx);
  w.put(r.terrain.ny);
  w.put(static_cast<std::uint32_t>(r.terrain.height_m.size()));
  for (float h : r.terrain.height_m) w.put(h);
  w.put(static_cast<std::uint32_t>(r.terrain.ground_support.size()));
  for (std::uint8_t s : r.terrain.ground_support) w.put(s);
  w.put(static_cast<std::uint32_t>(r.clusters.size()));
  for (const ClusterRecord& c : r.clusters) {
    w.put(c.axis_point_sensor.x_m);
    w.put(c.axis_point_sensor.y_m);
    w.put(c.axis_point_sensor.z_m);
    w.put(c.radius_m);
    w.put(c.fitness);
    w.put_points(c.points_sensor);
  }
  return std::move(w.bytes());
}

bool decode_payload(std::span<const std::byte> bytes, PayloadRecord& r) {
  Reader rd(bytes);
  std::uint32_t version = 0, heights = 0, clusters = 0;
  if (!rd.get(version) || version < 1 || version > kBlobVersion) return false;
  if (!rd.get(r.stamp_ns) || !rd.get_pose(r.map_from_sensor) || !rd.get_points(r.path_sensor))
    return false;
  if (!rd.get(r.terrain.origin_x_m) || !rd.get(r.terrain.origin_y_m) ||
      !rd.get(r.terrain.resolution_m) || !rd.get(r.terrain.nx) || !rd.get(r.terrain.ny) ||
      !rd.get(heights) || rd.remaining() / 4 < heights)
    return false;
  if (static_cast<std::uint64_t>(r.terrain.nx) * r.terrain.ny != heights) return false;
  r.terrain.height_m.resize(heights);
  for (float& h : r.terrain.height_m) rd.get(h);
  r.terrain.ground_support.clear();
  if (version >= 2) {
    std::uint32_t supports = 0;
    if (!rd.get(supports) || rd.remaining() < supports) return false;
    if (supports != 0 && supports != heights) return false;
    r.terrain.ground_support.resize(supports);
    for (std::uint8_t& s : r.terrain.ground_support) rd.get(s);
  }
  if (!rd.get(clusters) || rd.remaining() / 24 < clusters) return false;
  r.clusters.resize(clusters);
  for (ClusterRecord& c : r.clusters) {
    if (!rd.get(c.axis_point_sensor.x_m) || !rd.get(c.axis_point_sensor.y_m) ||
        !rd.get(c.axis_point_sensor.z_m) || !rd.get(c.radius_m) || !rd.get(c.fitness) ||
        !rd.get_points(c.points_sensor))
      return false;
  }
  return rd.at_end();
}

std::vector<std::byte> encode_pose_graph(std::uint64_t version,
                                         std::span<const StampedPose> keyframes) {
  Writer w;
  w.put(kBlobVersion);
  w.put(version);
  w.put(static_cast<std::uint32_t>(keyframes.size()));
  for (const StampedPose& k : keyframes) {
    w.put(k.stamp_ns);
    w.put_pose(k.pose);
  }
  return std::move(w.bytes());
}

bool decode_pose_graph(std::span<const std::byte> bytes, PoseGraphRecord& g) {
  Reader rd(bytes);
  std::uint32_t version = 0, n = 0;
  if (!rd.get(version) || version != kBlobVersion || !rd.get(g.version) || !rd.get(n) ||
      rd.remaining() / 64 < n)
    return false;
  g.keyframes.resize(n);
  for (StampedPose& k : g.keyframes) {
    if (!rd.get(k.stamp_ns) || !rd.get_pose(k.pose)) return false;
  }
  return rd.at_end();
}

}  // namespace

struct TreeStore::Db {
  sqlite3* handle = nullptr;
  ~Db() {
    if (handle != nullptr) sqlite3_close(handle);
  }
  Error error(const std::string& path, const std::string& what) const {
    const int code = handle != nullptr ? sqlite3_extended_errcode(handle) : SQLITE_ERROR;
    std::string message = path + ": " + what + ": " +
                          (handle != nullptr ? sqlite3_errmsg(handle) : "cannot allocate");
    if ((code & 0xFF) == SQLITE_FULL) message += " (disk full)";
    return fail(ErrorCode::kIo, message);
  }
  Status exec(const std::string& path, const char* sql) const {
    char* msg = nullptr;
    if (sqlite3_exec(handle, sql, nullptr, nullptr, &msg) != SQLITE_OK) {
      Error e = error(path, std::string("'") + sql + "'");
      sqlite3_free(msg);
      return e;
    }
    return {};
  }
};

namespace {

/// A prepared statement, finalised on scope exit.
struct Statement {
  sqlite3_stmt* s = nullptr;
  Statement(sqlite3* db, const char* sql) { sqlite3_prepare_v2(db, sql, -1, &s, nullptr); }
  ~Statement() { sqlite3_finalize(s); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
};

std::span<const std::byte> column_blob(sqlite3_stmt* s, int column) {
  const void* data = sqlite3_column_blob(s, column);
  const int n = sqlite3_column_bytes(s, column);
  if (data == nullptr || n <= 0) return {};
  return {static_cast<const std::byte*>(data), static_cast<std::size_t>(n)};
}

}  // namespace

TreeStore::TreeStore(std::string path, std::unique_ptr<Db> db)
    : path_(std::move(path)), db_(std::move(db)) {}
TreeStore::~TreeStore() = default;

Result<std::unique_ptr<TreeStore>> TreeStore::open(const std::string& directory) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec)
    return fail(ErrorCode::kIo, directory + ": cannot create the store folder: " + ec.message());
  const std::string path = directory + "/trees.sqlite";
  auto db = std::make_unique<Db>();
  if (sqlite3_open_v2(path.c_str(), &db->handle,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    return db->error(path, "cannot open the tree store");
  }
  sqlite3_busy_timeout(db->handle, 5000);
  // WAL: a commit appends to the log and a crash leaves the database as of the last commit;
  // synchronous=FULL: the log is fsync'ed at every commit, so a returned append is durable.
  for (const char* sql :
       {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL",
        "CREATE TABLE IF NOT EXISTS payloads (seq INTEGER PRIMARY KEY AUTOINCREMENT, "
        "stamp_ns INTEGER NOT NULL UNIQUE, crc INTEGER NOT NULL, data BLOB NOT NULL)",
        "CREATE TABLE IF NOT EXISTS pose_graph (id INTEGER PRIMARY KEY CHECK (id = 1), "
        "version INTEGER NOT NULL, crc INTEGER NOT NULL, data BLOB NOT NULL)",
        "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)"}) {
    if (auto s = db->exec(path, sql); !s) return std::move(s).error();
  }
  return std::unique_ptr<TreeStore>(new TreeStore(path, std::move(db)));
}

Status TreeStore::append_payload(const PayloadRecord& record, std::span<const MetaEntry> meta) {
  const std::vector<std::byte> blob = encode_payload(record);
  const std::string what = "payload " + std::to_string(record.stamp_ns) + " not stored";
  // One transaction: the payload row and the meta rows commit (one WAL fsync) or vanish together.
  // Every path out of it either commits or rolls back, so the connection is back in autocommit
  // mode afterwards (a transaction left open would swallow later set_meta calls until close).
  if (sqlite3_get_autocommit(db_->handle) == 0) {
    return fail(ErrorCode::kInternal, path_ + ": " + what + ": a transaction is still open");
  }
  if (auto s = db_->exec(path_, "BEGIN IMMEDIATE"); !s) return db_->error(path_, what + " (begin)");
  const auto rollback = [this](Error e) -> Status {
    // Fails harmlessly when SQLite already rolled back (e.g. after a failed COMMIT).
    if (sqlite3_get_autocommit(db_->handle) == 0) (void)db_->exec(path_, "ROLLBACK");
    if (sqlite3_get_autocommit(db_->handle) == 0) {
      e.message += " (and the transaction could not be rolled back)";
    }
    return e;
  };
  {
    Statement st(db_->handle, "INSERT INTO payloads (stamp_ns, crc, data) VALUES (?, ?, ?)");
    if (st.s == nullptr) return rollback(db_->error(path_, "prepare insert"));
    sqlite3_bind_int64(st.s, 1, record.stamp_ns);
    sqlite3_bind_int64(st.s, 2, crc32(blob));
    sqlite3_bind_blob64(st.s, 3, blob.data(), blob.size(), SQLITE_STATIC);
    const int rc = sqlite3_step(st.s);
    if ((rc & 0xFF) == SQLITE_CONSTRAINT) {
      return rollback(
          fail(ErrorCode::kInvalidArgument,
               path_ + ": payload " + std::to_string(record.stamp_ns) + " is already stored"));
    }
    if (rc != SQLITE_DONE) return rollback(db_->error(path_, what));
  }
  for (const MetaEntry& m : meta) {
    Statement st(db_->handle, "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)");
    if (st.s == nullptr) return rollback(db_->error(path_, "prepare meta"));
    sqlite3_bind_text(st.s, 1, m.key.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st.s, 2, m.value.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(st.s) != SQLITE_DONE) {
      return rollback(db_->error(path_, what + " (meta '" + m.key + "')"));
    }
  }
  if (auto s = db_->exec(path_, "COMMIT"); !s) {
    return rollback(db_->error(path_, what + " (commit)"));
  }
  return {};
}

Status TreeStore::append_pose_graph(std::uint64_t version, std::span<const StampedPose> keyframes) {
  const std::vector<std::byte> blob = encode_pose_graph(version, keyframes);
  Statement st(db_->handle,
               "INSERT OR REPLACE INTO pose_graph (id, version, crc, data) VALUES (1, ?, ?, ?)");
  if (st.s == nullptr) return db_->error(path_, "prepare pose graph");
  sqlite3_bind_int64(st.s, 1, static_cast<sqlite3_int64>(version));
  sqlite3_bind_int64(st.s, 2, crc32(blob));
  sqlite3_bind_blob64(st.s, 3, blob.data(), blob.size(), SQLITE_STATIC);
  if (sqlite3_step(st.s) != SQLITE_DONE) {
    return db_->error(path_, "pose graph " + std::to_string(version) + " not stored");
  }
  return {};
}

Status TreeStore::set_meta(const std::string& key, const std::string& value) {
  Statement st(db_->handle, "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)");
  if (st.s == nullptr) return db_->error(path_, "prepare meta");
  sqlite3_bind_text(st.s, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st.s, 2, value.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return db_->error(path_, "meta '" + key + "' not stored");
  return {};
}

Result<std::optional<std::string>> TreeStore::meta(const std::string& key) const {
  Statement st(db_->handle, "SELECT value FROM meta WHERE key = ?");
  if (st.s == nullptr) return db_->error(path_, "prepare meta");
  sqlite3_bind_text(st.s, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(st.s);
  if (rc == SQLITE_DONE) return std::optional<std::string>{};
  if (rc != SQLITE_ROW) return db_->error(path_, "meta '" + key + "'");
  const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(st.s, 0));
  return std::optional<std::string>(text != nullptr ? text : "");
}

Result<StoreContents> TreeStore::load() const {
  StoreContents out;
  {
    Statement st(db_->handle, "SELECT seq, stamp_ns, crc, data FROM payloads ORDER BY seq");
    if (st.s == nullptr) return db_->error(path_, "prepare load");
    int rc = 0;
    while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
      const auto seq = sqlite3_column_int64(st.s, 0);
      const auto stamp = sqlite3_column_int64(st.s, 1);
      const auto crc = static_cast<std::uint32_t>(sqlite3_column_int64(st.s, 2));
      const auto blob = column_blob(st.s, 3);
      PayloadRecord r;
      if (crc32(blob) != crc || !decode_payload(blob, r) || r.stamp_ns != stamp) {
        return fail(ErrorCode::kParse, path_ + ": payload record " + std::to_string(seq) +
                                           " (stamp " + std::to_string(stamp) +
                                           "): checksum or layout mismatch, the record is corrupt");
      }
      out.payloads.push_back(std::move(r));
    }
    if (rc != SQLITE_DONE) return db_->error(path_, "load payloads");
  }
  Statement st(db_->handle, "SELECT version, crc, data FROM pose_graph WHERE id = 1");
  if (st.s == nullptr) return db_->error(path_, "prepare load pose graph");
  if (sqlite3_step(st.s) == SQLITE_ROW) {
    const auto crc = static_cast<std::uint32_t>(sqlite3_column_int64(st.s, 1));
    const auto blob = column_blob(st.s, 2);
    PoseGraphRecord g;
    if (crc32(blob) != crc || !decode_pose_graph(blob, g)) {
      return fail(ErrorCode::kParse, path_ + ": pose graph record: checksum or layout mismatch");
    }
    out.pose_graph = std::move(g);
  }
  return out;
}

Result<std::uint64_t> TreeStore::payload_count() const {
  Statement st(db_->handle, "SELECT COUNT(*) FROM payloads");
  if (st.s == nullptr || sqlite3_step(st.s) != SQLITE_ROW) return db_->error(path_, "count");
  return static_cast<std::uint64_t>(sqlite3_column_int64(st.s, 0));
}

}  // namespace sylva::store
