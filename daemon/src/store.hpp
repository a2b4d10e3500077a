// gaitd's persistence: strides and daemon sessions in one SQLite file (docs/store.md).
//
// The database is in WAL mode with synchronous=FULL, so add_stride() returns only once the
// stride is on disk: the daemon announces a stride to clients after add_stride() returns,
// and neither a crash (kill -9) nor a power loss loses a stride a client saw.
//
// A Store is one SQLite connection and is not thread-safe: use it from one thread (the
// daemon's io_context). Other processes (gaitctl, the sqlite3 shell) may read the file
// while the daemon writes it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace gaitd::daemon {

// A store problem. The message is one line naming the database path and, when SQLite
// reported the problem, SQLite's message: "store /var/lib/gaitd/gaitd.db: ...: <errmsg>".
class StoreError : public std::runtime_error {
 public:
  explicit StoreError(const std::string& message, int sqlite_code = 0)
      : std::runtime_error(message), code_(sqlite_code) {}
  // The extended SQLite result code (e.g. SQLITE_CONSTRAINT_PRIMARYKEY for a duplicate
  // stride), 0 when the problem was found by the Store itself.
  int sqlite_code() const { return code_; }

 private:
  int code_;
};

struct StoredStride {
  static constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();

  std::string device;
  std::uint64_t index = 0;            // per device, monotonic across restarts (next_stride_index)
  std::int64_t session = 0;           // a session id from begin_session()
  double time_unix_s = 0;             // wall-clock time when the stride was computed, s since 1970
  double t_start_s = 0, t_end_s = 0;  // sensor time, s
  double length_m = 0;
  bool valid = true;
  std::string reason;  // why invalid; empty when valid
  std::string json;    // the exact STRIDE object (one line, no newline) as announced
  // Schema version 2 (protocol 1.5). A stride stored by an older gaitd has none of them:
  // samples_lost nullopt, notes empty, every time NaN.
  std::optional<std::uint32_t> samples_lost;  // samples missing in bridged gaps of the motion
  std::string notes;                          // StrideNote words ("gap"); empty when none
  // The gait events (StrideResult), sensor time, s; NaN when not found (NULL in the table).
  double t_pre_ic_s = kUnknown, t_fc_s = kUnknown, t_ic_s = kUnknown;
  double stride_time_s = kUnknown, stance_time_s = kUnknown, swing_time_s = kUnknown;
};

struct SessionInfo {
  std::int64_t id = 0;
  double started_unix_s = 0;
  std::optional<double> ended_unix_s;  // set by end_session() only
  std::string end_state;               // "running", "clean" or "unclean"
  std::string release;
  std::string config_path;
  std::uint64_t strides = 0;  // strides stored in this session (after any pruning)
};

class Store {
 public:
  // Opens or creates the database. The parent directory must exist. Creates or migrates
  // the schema (PRAGMA user_version), sets WAL, synchronous=FULL, a busy timeout and
  // foreign keys. Throws StoreError.
  explicit Store(const std::filesystem::path& db);
  ~Store();  // a clean close checkpoints the WAL into the database file
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // A new session (returns its id); earlier sessions still "running" (the daemon died
  // without end_session) become "unclean". config_text: the configuration file's contents.
  std::int64_t begin_session(double started_unix_s, std::string_view release,
                             std::string_view config_path, std::string_view config_text);
  // Marks a running session "clean". Throws when the session is not running.
  void end_session(std::int64_t id, double ended_unix_s);

  // max(index) + 1 over the device's stored strides, 0 when it has none.
  std::uint64_t next_stride_index(std::string_view device);

  // One transaction, durable on return. A (device, index) already stored, an unknown
  // session, an index above INT64_MAX or a json with a newline throw StoreError.
  void add_stride(const StoredStride& stride);
  // All in one transaction: either every stride is stored or (on StoreError) none is.
  void add_strides(std::span<const StoredStride> strides);

  // Strides with index >= since, at most limit of them. device given: that device's, by
  // index; otherwise all devices', by (time_unix_s, device, index). *more (if given) tells
  // whether further strides matched beyond the limit.
  std::vector<StoredStride> strides(const std::optional<std::string>& device, std::uint64_t since,
                                    std::size_t limit, bool* more = nullptr) const;
  // The device's stride with the highest index.
  std::optional<StoredStride> latest(std::string_view device) const;
  std::uint64_t stride_count() const;

  std::vector<SessionInfo> sessions() const;                         // by id
  std::optional<std::string> session_config(std::int64_t id) const;  // config_text

  // Retention (none unless called): deletes strides computed before before_unix_s, except
  // each device's latest stride, which keeps next_stride_index monotonic. Returns how many
  // were deleted. Sessions are kept.
  std::uint64_t prune_strides_before(double before_unix_s);

  std::string integrity_check() const;  // PRAGMA integrity_check: "ok" when fine
  const std::filesystem::path& path() const { return path_; }

  static constexpr int kSchemaVersion = 2;           // PRAGMA user_version
  static constexpr int kApplicationId = 0x67616974;  // PRAGMA application_id, "gait"

 private:
  struct Impl;
  std::filesystem::path path_;
  std::unique_ptr<Impl> impl_;
};

// The store's owner: an exclusive lock (flock(2)) on <db>.lock, held while it lives, so
// that a second gaitd on the same store stops at once with a message naming the first one's
// pid, instead of colliding with its stride indices (and marking its running session
// unclean). The daemon takes it before it opens the store. Readers (gaitctl, the sqlite3
// shell, a Store of a test) do not take it. The file holds the owner's pid; it is left in
// place when the lock is released (removing it would race with the next owner).
class StoreLock {
 public:
  // Throws StoreError: "store DB: in use by another gaitd (pid N, which holds DB.lock)", or
  // the directory or the lock file cannot be opened.
  explicit StoreLock(const std::filesystem::path& db);
  ~StoreLock();
  StoreLock(const StoreLock&) = delete;
  StoreLock& operator=(const StoreLock&) = delete;
  const std::string& path() const { return path_; }  // the lock file

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace gaitd::daemon
