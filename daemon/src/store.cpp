#include "store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <system_error>
#include <utility>

namespace gaitd::daemon {
namespace {

constexpr int kBusyTimeoutMs = 5000;  // wait this long for another connection's lock

// Version 1 of the schema (docs/store.md). A rowid table with a UNIQUE (device, idx) rather
// than WITHOUT ROWID: a row holds the ~1 kB STRIDE JSON, too large for a clustered key.
// Non-finite numbers of an invalid stride are stored as NULL.
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE sessions (
  id             INTEGER PRIMARY KEY,
  started_unix_s REAL NOT NULL,
  ended_unix_s   REAL,
  end_state      TEXT NOT NULL DEFAULT 'running'
                 CHECK (end_state IN ('running', 'clean', 'unclean')),
  release        TEXT NOT NULL,
  config_path    TEXT NOT NULL,
  config_text    TEXT NOT NULL
) STRICT;
CREATE TABLE strides (
  id          INTEGER PRIMARY KEY,
  device      TEXT NOT NULL,
  idx         INTEGER NOT NULL CHECK (idx >= 0),
  session     INTEGER NOT NULL REFERENCES sessions (id),
  time_unix_s REAL NOT NULL,
  t_start_s   REAL,
  t_end_s     REAL,
  length_m    REAL,
  valid       INTEGER NOT NULL CHECK (valid IN (0, 1)),
  reason      TEXT,
  json        TEXT NOT NULL,
  UNIQUE (device, idx)
) STRICT;
CREATE INDEX strides_by_time ON strides (time_unix_s, device, idx);
CREATE INDEX strides_by_session ON strides (session);
)sql";

// Version 2 (protocol 1.5): samples_lost, notes and the gait events of each stride. A store
// of version 1 gets the columns in place (its strides NULL in them: not measured then); a new
// store is created as version 1 and gets them the same way, so that both have one schema.
constexpr const char* kSchemaV2 = R"sql(
ALTER TABLE strides ADD COLUMN samples_lost INTEGER CHECK (samples_lost >= 0);
ALTER TABLE strides ADD COLUMN notes TEXT;
ALTER TABLE strides ADD COLUMN t_pre_ic_s REAL;
ALTER TABLE strides ADD COLUMN t_fc_s REAL;
ALTER TABLE strides ADD COLUMN t_ic_s REAL;
ALTER TABLE strides ADD COLUMN stride_time_s REAL;
ALTER TABLE strides ADD COLUMN stance_time_s REAL;
ALTER TABLE strides ADD COLUMN swing_time_s REAL;
)sql";

constexpr const char* kStrideColumns =
    "device, idx, session, time_unix_s, t_start_s, t_end_s, length_m, valid, reason, json, "
    "samples_lost, notes, t_pre_ic_s, t_fc_s, t_ic_s, stride_time_s, stance_time_s, "
    "swing_time_s";

struct DbClose {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using DbPtr = std::unique_ptr<sqlite3, DbClose>;

struct StmtFinalize {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using StmtPtr = std::unique_ptr<sqlite3_stmt, StmtFinalize>;

}  // namespace

struct Store::Impl {
  std::string path;  // for messages
  DbPtr db;

  [[noreturn]] void fail(std::string_view what, int rc) const {
    const int code = db ? sqlite3_extended_errcode(db.get()) : rc;
    const char* msg = db ? sqlite3_errmsg(db.get()) : sqlite3_errstr(rc);
    throw StoreError("store " + path + ": " + std::string(what) + ": " + msg, code);
  }
  [[noreturn]] void fail(std::string_view what) const {
    throw StoreError("store " + path + ": " + std::string(what));
  }

  void exec(const char* sql, std::string_view what) const {
    if (const int rc = sqlite3_exec(db.get(), sql, nullptr, nullptr, nullptr); rc != SQLITE_OK)
      fail(what, rc);
  }

  StmtPtr prepare(const char* sql) const {
    sqlite3_stmt* raw = nullptr;
    const int rc = sqlite3_prepare_v3(db.get(), sql, -1, SQLITE_PREPARE_PERSISTENT, &raw, nullptr);
    StmtPtr s(raw);
    if (rc != SQLITE_OK)
      fail(std::string("cannot prepare \"") + sql + "\"", rc);
    return s;
  }

  // One use of a kept statement: bind, step, read columns; reset and unbound on destruction.
  class Use {
   public:
    Use(const Impl& impl, const StmtPtr& stmt, std::string_view what)
        : impl_(impl), s_(stmt.get()), what_(what) {}
    ~Use() {
      sqlite3_reset(s_);
      sqlite3_clear_bindings(s_);
    }
    Use(const Use&) = delete;
    Use& operator=(const Use&) = delete;

    Use& bind(int i, std::int64_t v) { return check(sqlite3_bind_int64(s_, i, v)); }
    Use& bind(int i, double v) {
      return check(std::isnan(v) ? sqlite3_bind_null(s_, i) : sqlite3_bind_double(s_, i, v));
    }
    // The text must outlive the Use (bound without a copy; unbound in the destructor).
    Use& bind(int i, std::string_view v) {
      return check(sqlite3_bind_text64(s_, i, v.data(), v.size(), SQLITE_STATIC, SQLITE_UTF8));
    }
    Use& bind_null(int i) { return check(sqlite3_bind_null(s_, i)); }

    bool step() {  // true: a row is ready
      const int rc = sqlite3_step(s_);
      if (rc == SQLITE_ROW)
        return true;
      if (rc == SQLITE_DONE)
        return false;
      impl_.fail(what_, rc);
    }
    void run() {
      if (step())
        impl_.fail(std::string(what_) + ": unexpected result row");
    }

    bool is_null(int c) const { return sqlite3_column_type(s_, c) == SQLITE_NULL; }
    std::int64_t int64(int c) const { return sqlite3_column_int64(s_, c); }
    double real(int c) const {
      return is_null(c) ? std::numeric_limits<double>::quiet_NaN() : sqlite3_column_double(s_, c);
    }
    std::string text(int c) const {
      const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, c));
      const int n = sqlite3_column_bytes(s_, c);  // after column_text: the UTF-8 length
      return p ? std::string(p, static_cast<std::size_t>(n)) : std::string();
    }

   private:
    Use& check(int rc) {
      if (rc != SQLITE_OK)
        impl_.fail(std::string(what_) + ": cannot bind a parameter", rc);
      return *this;
    }
    const Impl& impl_;
    sqlite3_stmt* s_;
    std::string_view what_;
  };

  // BEGIN IMMEDIATE (take the write lock now, so the commit cannot fail with SQLITE_BUSY on
  // a lock upgrade); rolled back unless committed.
  class Transaction {
   public:
    Transaction(const Impl& impl, std::string_view what) : impl_(impl), what_(what) {
      Use(impl_, impl_.begin, what_).run();
    }
    ~Transaction() {
      if (!done_ && !sqlite3_get_autocommit(impl_.db.get())) {
        sqlite3_step(impl_.rollback.get());
        sqlite3_reset(impl_.rollback.get());
      }
    }
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;
    void commit() {
      Use(impl_, impl_.commit, what_).run();
      done_ = true;
    }

   private:
    const Impl& impl_;
    std::string_view what_;
    bool done_ = false;
  };

  // Kept statements (declared after db: destroyed, i.e. finalized, before it is closed).
  StmtPtr begin, commit, rollback;
  StmtPtr mark_unclean, insert_session, end_session, sessions, session_config;
  StmtPtr insert_stride, next_index, count, latest, by_device, all_devices, prune;

  std::string pragma_text(const char* sql, std::string_view what) const {
    StmtPtr s = prepare(sql);
    Use u(*this, s, what);
    if (!u.step())
      fail(std::string(what) + ": no result");
    return u.text(0);
  }
  std::int64_t pragma_int(const char* sql, std::string_view what) const {
    StmtPtr s = prepare(sql);
    Use u(*this, s, what);
    if (!u.step())
      fail(std::string(what) + ": no result");
    return u.int64(0);
  }

  void migrate();
  void insert(const StoredStride& s);
  static StoredStride read_stride(const Use& u);
};

void Store::Impl::migrate() {
  // BEGIN IMMEDIATE: two processes opening a new file at once do not both create the schema.
  exec("BEGIN IMMEDIATE", "cannot start the schema transaction");
  try {
    const std::int64_t version = pragma_int("PRAGMA user_version", "cannot read user_version");
    const std::int64_t app = pragma_int("PRAGMA application_id", "cannot read application_id");
    if (version > kSchemaVersion)
      fail("schema version " + std::to_string(version) + " is newer than this gaitd's (" +
           std::to_string(kSchemaVersion) + ")");
    if (version == 0) {
      if (pragma_int("SELECT count(*) FROM sqlite_schema", "cannot read the schema") != 0)
        fail("not a gaitd store (it has tables but no schema version)");
      exec(kSchemaV1, "cannot create the schema");
      exec(("PRAGMA application_id = " + std::to_string(kApplicationId)).c_str(),
           "cannot set application_id");
    } else if (app != kApplicationId) {
      fail("not a gaitd store (application_id " + std::to_string(app) + ")");
    }
    // Each later version's changes, in order, from the version the file has.
    if (version < 2)
      exec(kSchemaV2, "cannot migrate the schema to version 2");
    exec(("PRAGMA user_version = " + std::to_string(kSchemaVersion)).c_str(),
         "cannot set user_version");
    exec("COMMIT", "cannot commit the schema");
  } catch (...) {
    if (!sqlite3_get_autocommit(db.get()))
      sqlite3_exec(db.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

void Store::Impl::insert(const StoredStride& s) {
  const std::string what = "cannot store stride " + s.device + " #" + std::to_string(s.index);
  if (s.index > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
    fail(what + ": index above 2^63-1");
  if (s.json.find('\n') != std::string::npos)
    fail(what + ": its JSON spans several lines");
  Use u(*this, insert_stride, what);
  u.bind(1, std::string_view(s.device))
      .bind(2, static_cast<std::int64_t>(s.index))
      .bind(3, s.session)
      .bind(4, s.time_unix_s)
      .bind(5, s.t_start_s)
      .bind(6, s.t_end_s)
      .bind(7, s.length_m)
      .bind(8, std::int64_t{s.valid ? 1 : 0});
  if (s.reason.empty())
    u.bind_null(9);
  else
    u.bind(9, std::string_view(s.reason));
  u.bind(10, std::string_view(s.json));
  if (s.samples_lost)
    u.bind(11, std::int64_t{*s.samples_lost});
  else
    u.bind_null(11);
  if (s.notes.empty())
    u.bind_null(12);
  else
    u.bind(12, std::string_view(s.notes));
  u.bind(13, s.t_pre_ic_s)
      .bind(14, s.t_fc_s)
      .bind(15, s.t_ic_s)
      .bind(16, s.stride_time_s)
      .bind(17, s.stance_time_s)
      .bind(18, s.swing_time_s);
  u.run();
}

StoredStride Store::Impl::read_stride(const Use& u) {
  StoredStride s;
  s.device = u.text(0);
  s.index = static_cast<std::uint64_t>(u.int64(1));
  s.session = u.int64(2);
  s.time_unix_s = u.real(3);
  s.t_start_s = u.real(4);
  s.t_end_s = u.real(5);
  s.length_m = u.real(6);
  s.valid = u.int64(7) != 0;
  s.reason = u.text(8);
  s.json = u.text(9);
  if (!u.is_null(10))
    s.samples_lost = static_cast<std::uint32_t>(u.int64(10));
  s.notes = u.text(11);
  s.t_pre_ic_s = u.real(12);
  s.t_fc_s = u.real(13);
  s.t_ic_s = u.real(14);
  s.stride_time_s = u.real(15);
  s.stance_time_s = u.real(16);
  s.swing_time_s = u.real(17);
  return s;
}

namespace {

// SQLite says only "unable to open database file" for a missing directory: "directory D does
// not exist", or empty when it does.
std::string missing_directory(const std::filesystem::path& db) {
  const std::filesystem::path dir = db.parent_path().empty() ? "." : db.parent_path();
  std::error_code ec;
  if (std::filesystem::is_directory(dir, ec))
    return {};
  return "directory " + dir.string() + " does not exist" +
         (ec && ec != std::errc::no_such_file_or_directory ? " (" + ec.message() + ")" : "");
}

}  // namespace

Store::Store(const std::filesystem::path& db) : path_(db), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = db.string();
  if (const std::string missing = missing_directory(db); !missing.empty())
    m.fail(missing);

  sqlite3* raw = nullptr;
  const int rc =
      sqlite3_open_v2(m.path.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  m.db.reset(raw);  // closed even when the open failed
  if (rc != SQLITE_OK)
    m.fail("cannot open", rc);
  sqlite3_extended_result_codes(m.db.get(), 1);
  if (const int brc = sqlite3_busy_timeout(m.db.get(), kBusyTimeoutMs); brc != SQLITE_OK)
    m.fail("cannot set the busy timeout", brc);

  // The first statement reads the file: a file that is not a database fails here.
  const std::string mode = m.pragma_text("PRAGMA journal_mode = WAL", "cannot set WAL mode");
  if (mode != "wal")
    m.fail("cannot use WAL (journal mode stays \"" + mode + "\")");
  // FULL: each commit fsyncs the WAL, so a stride survives a power loss, not only a crash.
  m.exec("PRAGMA synchronous = FULL", "cannot set synchronous=FULL");
  m.exec("PRAGMA foreign_keys = ON", "cannot enable foreign keys");
  m.migrate();

  m.begin = m.prepare("BEGIN IMMEDIATE");
  m.commit = m.prepare("COMMIT");
  m.rollback = m.prepare("ROLLBACK");
  m.mark_unclean =
      m.prepare("UPDATE sessions SET end_state = 'unclean' WHERE end_state = 'running'");
  m.insert_session = m.prepare(
      "INSERT INTO sessions (started_unix_s, release, config_path, config_text) "
      "VALUES (?1, ?2, ?3, ?4)");
  m.end_session = m.prepare(
      "UPDATE sessions SET end_state = 'clean', ended_unix_s = ?2 "
      "WHERE id = ?1 AND end_state = 'running'");
  m.sessions = m.prepare(
      "SELECT id, started_unix_s, ended_unix_s, end_state, release, config_path, "
      "(SELECT count(*) FROM strides WHERE strides.session = sessions.id) "
      "FROM sessions ORDER BY id");
  m.session_config = m.prepare("SELECT config_text FROM sessions WHERE id = ?1");
  m.insert_stride = m.prepare((std::string("INSERT INTO strides (") + kStrideColumns +
                               ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, "
                               "?14, ?15, ?16, ?17, ?18)")
                                  .c_str());
  m.next_index = m.prepare("SELECT max(idx) FROM strides WHERE device = ?1");
  m.count = m.prepare("SELECT count(*) FROM strides");
  m.latest = m.prepare((std::string("SELECT ") + kStrideColumns +
                        " FROM strides WHERE device = ?1 ORDER BY idx DESC LIMIT 1")
                           .c_str());
  m.by_device = m.prepare((std::string("SELECT ") + kStrideColumns +
                           " FROM strides WHERE device = ?1 AND idx >= ?2 ORDER BY idx LIMIT ?3")
                              .c_str());
  m.all_devices =
      m.prepare((std::string("SELECT ") + kStrideColumns +
                 " FROM strides WHERE idx >= ?1 ORDER BY time_unix_s, device, idx LIMIT ?2")
                    .c_str());
  m.prune = m.prepare(
      "DELETE FROM strides WHERE time_unix_s < ?1 AND idx < "
      "(SELECT max(s.idx) FROM strides AS s WHERE s.device = strides.device)");
}

Store::~Store() = default;  // statements finalized, then sqlite3_close_v2 (checkpoints)

std::int64_t Store::begin_session(double started_unix_s, std::string_view release,
                                  std::string_view config_path, std::string_view config_text) {
  Impl& m = *impl_;
  constexpr std::string_view what = "cannot begin a session";
  Impl::Transaction tx(m, what);
  Impl::Use(m, m.mark_unclean, what).run();
  Impl::Use(m, m.insert_session, what)
      .bind(1, started_unix_s)
      .bind(2, release)
      .bind(3, config_path)
      .bind(4, config_text)
      .run();
  const std::int64_t id = sqlite3_last_insert_rowid(m.db.get());
  tx.commit();
  return id;
}

void Store::end_session(std::int64_t id, double ended_unix_s) {
  Impl& m = *impl_;
  const std::string what = "cannot end session " + std::to_string(id);
  Impl::Use(m, m.end_session, what).bind(1, id).bind(2, ended_unix_s).run();
  if (sqlite3_changes64(m.db.get()) != 1)
    m.fail(what + ": no such running session");
}

std::uint64_t Store::next_stride_index(std::string_view device) {
  Impl& m = *impl_;
  Impl::Use u(m, m.next_index, "cannot read the last stride index");
  u.bind(1, device);
  if (!u.step() || u.is_null(0))
    return 0;
  return static_cast<std::uint64_t>(u.int64(0)) + 1;
}

void Store::add_stride(const StoredStride& stride) {
  // A single INSERT outside BEGIN is its own transaction: committed (WAL fsynced) on return.
  impl_->insert(stride);
}

void Store::add_strides(std::span<const StoredStride> strides) {
  if (strides.empty())
    return;
  Impl& m = *impl_;
  Impl::Transaction tx(m, "cannot store strides");
  for (const StoredStride& s : strides)
    m.insert(s);
  tx.commit();
}

std::vector<StoredStride> Store::strides(const std::optional<std::string>& device,
                                         std::uint64_t since, std::size_t limit, bool* more) const {
  const Impl& m = *impl_;
  std::vector<StoredStride> out;
  if (more)
    *more = false;
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  if (since > kMax)
    return out;
  // One row beyond the limit tells whether there are more.
  const auto fetch = static_cast<std::int64_t>(std::min<std::uint64_t>(limit, kMax - 1) + 1);
  Impl::Use u(m, device ? m.by_device : m.all_devices, "cannot read strides");
  if (device)
    u.bind(1, std::string_view(*device)).bind(2, static_cast<std::int64_t>(since)).bind(3, fetch);
  else
    u.bind(1, static_cast<std::int64_t>(since)).bind(2, fetch);
  while (u.step()) {
    if (out.size() == limit) {
      if (more)
        *more = true;
      break;
    }
    out.push_back(Impl::read_stride(u));
  }
  return out;
}

std::optional<StoredStride> Store::latest(std::string_view device) const {
  const Impl& m = *impl_;
  Impl::Use u(m, m.latest, "cannot read the latest stride");
  u.bind(1, device);
  if (!u.step())
    return std::nullopt;
  return Impl::read_stride(u);
}

std::uint64_t Store::stride_count() const {
  const Impl& m = *impl_;
  Impl::Use u(m, m.count, "cannot count strides");
  u.step();
  return static_cast<std::uint64_t>(u.int64(0));
}

std::vector<SessionInfo> Store::sessions() const {
  const Impl& m = *impl_;
  Impl::Use u(m, m.sessions, "cannot read sessions");
  std::vector<SessionInfo> out;
  while (u.step()) {
    SessionInfo s;
    s.id = u.int64(0);
    s.started_unix_s = u.real(1);
    if (!u.is_null(2))
      s.ended_unix_s = u.real(2);
    s.end_state = u.text(3);
    s.release = u.text(4);
    s.config_path = u.text(5);
    s.strides = static_cast<std::uint64_t>(u.int64(6));
    out.push_back(std::move(s));
  }
  return out;
}

std::optional<std::string> Store::session_config(std::int64_t id) const {
  const Impl& m = *impl_;
  Impl::Use u(m, m.session_config, "cannot read a session's configuration");
  u.bind(1, id);
  if (!u.step())
    return std::nullopt;
  return u.text(0);
}

std::uint64_t Store::prune_strides_before(double before_unix_s) {
  Impl& m = *impl_;
  Impl::Use(m, m.prune, "cannot prune strides").bind(1, before_unix_s).run();
  return static_cast<std::uint64_t>(sqlite3_changes64(m.db.get()));
}

std::string Store::integrity_check() const {
  const Impl& m = *impl_;
  StmtPtr s = m.prepare("PRAGMA integrity_check");
  Impl::Use u(m, s, "cannot check integrity");
  std::string out;
  while (u.step()) {  // one row "ok", or one row per problem
    if (!out.empty())
      out += '\n';
    out += u.text(0);
  }
  return out;
}

StoreLock::StoreLock(const std::filesystem::path& db) : path_(db.string() + ".lock") {
  const std::string head = "store " + db.string() + ": ";
  if (const std::string missing = missing_directory(db); !missing.empty())
    throw StoreError(head + missing);
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0640);
  if (fd_ < 0)
    throw StoreError(head + "cannot open the lock file " + path_ + ": " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof(buf) - 1, 0);
    std::string owner(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
    owner.erase(std::find_if(owner.begin(), owner.end(), [](char c) { return c < '0' || c > '9'; }),
                owner.end());
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK) {
      throw StoreError(head + "in use by another gaitd (" +
                       (owner.empty() ? std::string() : "pid " + owner + ", ") + "which holds " +
                       path_ + ")");
    }
    throw StoreError(head + "cannot lock " + path_ + ": " + std::strerror(err));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 ||
      ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw StoreError(head + "cannot write " + path_ + ": " + std::strerror(err));
  }
}

StoreLock::~StoreLock() {
  if (fd_ >= 0)
    ::close(fd_);
}

}  // namespace gaitd::daemon
