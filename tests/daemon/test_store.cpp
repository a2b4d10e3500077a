// gaitd's SQLite store on real database files in a temporary directory, including a writer
// killed with SIGKILL while it stores strides (the "persist before announce" guarantee).
#include "store.hpp"
#include "store_writer.hpp"

#include <boost/asio/executor_work_guard.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace gaitd::daemon {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A STRIDE line shaped like the daemon's (the store keeps it verbatim).
std::string stride_line(const std::string& device, std::uint64_t index, std::int64_t session) {
  return R"({"class":"STRIDE","device":")" + device + R"(","index":)" + std::to_string(index) +
         R"(,"session":)" + std::to_string(session) +
         R"(,"time":"2024-05-01T10:00:00.000Z","t_start_s":1.25,"length_m":1.4321,"valid":true})";
}

StoredStride make_stride(const std::string& device, std::uint64_t index, std::int64_t session,
                         double time_unix_s) {
  StoredStride s;
  s.device = device;
  s.index = index;
  s.session = session;
  s.time_unix_s = time_unix_s;
  s.t_start_s = 1.25 + static_cast<double>(index);
  s.t_end_s = s.t_start_s + 1.1;
  s.length_m = 1.4 + 0.001 * static_cast<double>(index);
  s.json = stride_line(device, index, session);
  return s;
}

std::vector<std::uint64_t> indices(const std::vector<StoredStride>& v) {
  std::vector<std::uint64_t> out;
  for (const auto& s : v)
    out.push_back(s.index);
  return out;
}

// Runs one SQL statement on the file with a separate connection (for inspecting and for
// preparing odd files); returns the first column of the first row, "" when none.
std::string raw_sql(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  std::string out;
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
  const int rc = sqlite3_step(st);
  EXPECT_TRUE(rc == SQLITE_ROW || rc == SQLITE_DONE) << sqlite3_errmsg(h);
  if (rc == SQLITE_ROW && sqlite3_column_text(st, 0))
    out = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(h);
  return out;
}

// Runs SQL text of several statements on the file with a separate connection; returns
// SQLite's error message, "" when all went well.
std::string raw_exec(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  char* err = nullptr;
  std::string out;
  if (sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK)
    out = err ? err : "error";
  sqlite3_free(err);
  sqlite3_close(h);
  return out;
}

// The schema of version 1 as gaitd created it up to protocol 1.4 (docs/store.md), written
// here and not taken from the Store: a file as the old gaitd left it.
constexpr const char* kOldSchemaV1 = R"sql(
PRAGMA journal_mode = WAL;
BEGIN;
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
PRAGMA application_id = 1734437236;
PRAGMA user_version = 1;
COMMIT;
)sql";

// A STRIDE line as a gaitd of protocol 1.4 announced and stored it: no events.
std::string old_stride_line(const std::string& device, std::uint64_t index, bool valid) {
  return R"({"class":"STRIDE","device":")" + device + R"(","index":)" + std::to_string(index) +
         R"(,"session":1,"time":"2024-05-01T10:00:00.000Z","t_start_s":1.25,"length_m":1.4321,)"
         R"("n_samples":160,"valid":)" +
         (valid ? std::string("true}") : std::string(R"(false,"reason":"too_long"})"));
}

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("gaitd-store-" + std::to_string(::getpid()) + "-" +
                                        std::to_string(counter++) + "-" + info->name());
    fs::create_directories(dir_);
    db_ = dir_ / "gaitd.db";
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
  fs::path db_;
};

// One owner at a time (the daemon's StoreLock); readers do not need it; it is free again
// once released; a missing directory is named.
TEST_F(StoreTest, StoreLockAdmitsOneOwnerAtATime) {
  {
    StoreLock a(db_);
    EXPECT_EQ(a.path(), db_.string() + ".lock");
    try {
      StoreLock b(db_);
      ADD_FAILURE() << "a second lock was granted";
    } catch (const StoreError& e) {
      EXPECT_EQ(std::string(e.what()), "store " + db_.string() + ": in use by another gaitd (pid " +
                                           std::to_string(::getpid()) + ", which holds " +
                                           db_.string() + ".lock)");
    }
    Store reader(db_);
    EXPECT_EQ(reader.stride_count(), 0u);
  }
  StoreLock again(db_);
  const fs::path nowhere = dir_ / "missing" / "gaitd.db";
  try {
    StoreLock c(nowhere);
    ADD_FAILURE() << "a lock in a missing directory";
  } catch (const StoreError& e) {
    EXPECT_EQ(std::string(e.what()), "store " + nowhere.string() + ": directory " +
                                         (dir_ / "missing").string() + " does not exist");
  }
}

TEST_F(StoreTest, CreateAndReopenKeepsHistory) {
  {
    Store s(db_);
    EXPECT_EQ(s.path(), db_);
    EXPECT_EQ(s.stride_count(), 0u);
    EXPECT_EQ(s.next_stride_index("left_foot"), 0u);
    EXPECT_FALSE(s.latest("left_foot"));
    const auto id = s.begin_session(1000.0, "0.4.0", "/etc/gaitd/gaitd.toml", "[a]\nb = 1\n");
    for (std::uint64_t i = 0; i < 3; ++i)
      s.add_stride(make_stride("left_foot", i, id, 1000.0 + static_cast<double>(i)));
    for (std::uint64_t i = 0; i < 2; ++i)
      s.add_stride(make_stride("right_foot", i, id, 1000.5 + static_cast<double>(i)));
    s.end_session(id, 1010.0);
  }
  // A clean close checkpoints the WAL into the database and removes it.
  EXPECT_FALSE(fs::exists(db_.string() + "-wal"));
  EXPECT_EQ(raw_sql(db_, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(raw_sql(db_, "PRAGMA user_version"), std::to_string(Store::kSchemaVersion));

  {
    Store s(db_);
    EXPECT_EQ(s.stride_count(), 5u);
    EXPECT_EQ(s.next_stride_index("left_foot"), 3u);
    EXPECT_EQ(s.next_stride_index("right_foot"), 2u);
    EXPECT_EQ(s.next_stride_index("nose"), 0u);
    const auto last = s.latest("left_foot");
    ASSERT_TRUE(last);
    EXPECT_EQ(last->index, 2u);
    EXPECT_EQ(last->json, stride_line("left_foot", 2, 1));
    EXPECT_EQ(last->device, "left_foot");
    EXPECT_EQ(last->session, 1);
    EXPECT_DOUBLE_EQ(last->time_unix_s, 1002.0);
    EXPECT_DOUBLE_EQ(last->t_start_s, 3.25);
    EXPECT_DOUBLE_EQ(last->t_end_s, 4.35);
    EXPECT_DOUBLE_EQ(last->length_m, 1.402);
    EXPECT_TRUE(last->valid);
    EXPECT_EQ(last->reason, "");

    const auto id = s.begin_session(2000.0, "0.4.1", "/etc/gaitd/gaitd.toml", "");
    EXPECT_EQ(id, 2);
    s.add_stride(make_stride("left_foot", s.next_stride_index("left_foot"), id, 2000.0));
    s.end_session(id, 2001.0);
  }
  Store s(db_);
  EXPECT_EQ(s.next_stride_index("left_foot"), 4u);
  EXPECT_EQ(indices(s.strides("left_foot", 0, 10)), (std::vector<std::uint64_t>{0, 1, 2, 3}));
  const auto sessions = s.sessions();
  ASSERT_EQ(sessions.size(), 2u);
  EXPECT_EQ(sessions[0].release, "0.4.0");
  EXPECT_EQ(sessions[0].strides, 5u);
  EXPECT_EQ(sessions[1].release, "0.4.1");
  EXPECT_EQ(sessions[1].strides, 1u);
  EXPECT_EQ(s.session_config(1), "[a]\nb = 1\n");
  EXPECT_FALSE(s.session_config(3));
  EXPECT_EQ(s.integrity_check(), "ok");
}

TEST_F(StoreTest, SessionsNotEndedBecomeUnclean) {
  {
    Store s(db_);
    EXPECT_EQ(s.begin_session(100.0, "0.4.0", "/a.toml", "x"), 1);
    // Destroyed without end_session: as after a crash.
  }
  Store s(db_);
  auto sessions = s.sessions();
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_EQ(sessions[0].end_state, "running");  // until the next session begins

  const auto id = s.begin_session(200.0, "0.4.0", "/b.toml", "y");
  sessions = s.sessions();
  ASSERT_EQ(sessions.size(), 2u);
  EXPECT_EQ(sessions[0].id, 1);
  EXPECT_EQ(sessions[0].end_state, "unclean");
  EXPECT_FALSE(sessions[0].ended_unix_s);
  EXPECT_DOUBLE_EQ(sessions[0].started_unix_s, 100.0);
  EXPECT_EQ(sessions[0].config_path, "/a.toml");
  EXPECT_EQ(sessions[1].id, id);
  EXPECT_EQ(sessions[1].end_state, "running");

  s.end_session(id, 250.0);
  sessions = s.sessions();
  EXPECT_EQ(sessions[1].end_state, "clean");
  ASSERT_TRUE(sessions[1].ended_unix_s);
  EXPECT_DOUBLE_EQ(*sessions[1].ended_unix_s, 250.0);

  // Ending twice, an unclean session or an unknown one is an error.
  EXPECT_THROW(s.end_session(id, 260.0), StoreError);
  EXPECT_THROW(s.end_session(1, 260.0), StoreError);
  try {
    s.end_session(77, 260.0);
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr(db_.string()));
    EXPECT_THAT(e.what(), HasSubstr("session 77"));
  }
  // A new session after a clean one marks nothing.
  s.begin_session(300.0, "0.4.0", "/b.toml", "y");
  sessions = s.sessions();
  EXPECT_EQ(sessions[1].end_state, "clean");
  EXPECT_EQ(sessions[2].end_state, "running");
}

TEST_F(StoreTest, StridesFilterLimitAndMore) {
  Store s(db_);
  const auto id = s.begin_session(0.0, "r", "c", "");
  // Left at t = 10, 12, 14, 16, 18; right at 11, 12, 13: left #1 and right #1 share t = 12.
  std::vector<StoredStride> batch;
  for (std::uint64_t i = 0; i < 5; ++i)
    batch.push_back(make_stride("left", i, id, 10.0 + 2.0 * static_cast<double>(i)));
  for (std::uint64_t i = 0; i < 3; ++i)
    batch.push_back(make_stride("right", i, id, 11.0 + static_cast<double>(i)));
  s.add_strides(batch);
  EXPECT_EQ(s.stride_count(), 8u);

  bool more = true;
  auto all = s.strides(std::nullopt, 0, 100, &more);
  EXPECT_FALSE(more);
  ASSERT_EQ(all.size(), 8u);
  std::vector<std::string> order;
  for (const auto& x : all)
    order.push_back(x.device + std::to_string(x.index));
  EXPECT_EQ(order, (std::vector<std::string>{"left0", "right0", "left1", "right1", "right2",
                                             "left2", "left3", "left4"}));

  // since applies to every device's index.
  auto since1 = s.strides(std::nullopt, 2, 100, &more);
  EXPECT_EQ(since1.size(), 4u);  // left2, left3, left4, right2
  EXPECT_EQ(since1[0].device, "right");
  EXPECT_EQ(since1[0].index, 2u);

  auto page = s.strides(std::string("left"), 1, 2, &more);
  EXPECT_EQ(indices(page), (std::vector<std::uint64_t>{1, 2}));
  EXPECT_TRUE(more);
  page = s.strides(std::string("left"), 3, 2, &more);
  EXPECT_EQ(indices(page), (std::vector<std::uint64_t>{3, 4}));
  EXPECT_FALSE(more);  // exactly the rest
  page = s.strides(std::string("left"), 5, 2, &more);
  EXPECT_TRUE(page.empty());
  EXPECT_FALSE(more);
  page = s.strides(std::string("left"), 0, 0, &more);
  EXPECT_TRUE(page.empty());
  EXPECT_TRUE(more);
  page = s.strides(std::string("nobody"), 0, 10, &more);
  EXPECT_TRUE(page.empty());
  EXPECT_FALSE(more);
  EXPECT_EQ(s.strides(std::string("right"), 0, 10).size(), 3u);  // more may be null
  EXPECT_TRUE(s.strides(std::string("right"), UINT64_MAX, 10).empty());
  EXPECT_EQ(s.strides(std::nullopt, 0, SIZE_MAX).size(), 8u);
}

TEST_F(StoreTest, DuplicateStrideRejected) {
  Store s(db_);
  const auto id = s.begin_session(0.0, "r", "c", "");
  s.add_stride(make_stride("left", 0, id, 1.0));
  try {
    s.add_stride(make_stride("left", 0, id, 2.0));
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr(db_.string()));
    EXPECT_THAT(e.what(), HasSubstr("left #0"));
    EXPECT_THAT(e.what(), HasSubstr("UNIQUE constraint failed"));
    EXPECT_EQ(e.sqlite_code(), SQLITE_CONSTRAINT_UNIQUE);
  }
  EXPECT_EQ(s.stride_count(), 1u);
  EXPECT_DOUBLE_EQ(s.latest("left")->time_unix_s, 1.0);
  s.add_stride(make_stride("right", 0, id, 2.0));  // same index, other device: fine
  EXPECT_EQ(s.stride_count(), 2u);
}

TEST_F(StoreTest, AddStridesIsAtomic) {
  Store s(db_);
  const auto id = s.begin_session(0.0, "r", "c", "");
  s.add_strides(std::vector<StoredStride>{make_stride("left", 0, id, 1.0)});

  std::vector<StoredStride> batch{make_stride("left", 1, id, 2.0), make_stride("left", 2, id, 3.0),
                                  make_stride("left", 0, id, 4.0)};
  EXPECT_THROW(s.add_strides(batch), StoreError);
  EXPECT_EQ(s.stride_count(), 1u);
  EXPECT_EQ(s.next_stride_index("left"), 1u);

  // An unknown session (foreign key) fails the batch too.
  batch = {make_stride("left", 1, id, 2.0), make_stride("left", 2, id + 5, 3.0)};
  try {
    s.add_strides(batch);
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr("FOREIGN KEY constraint failed"));
  }
  EXPECT_EQ(s.stride_count(), 1u);

  // The store is usable after a failed batch (the transaction was rolled back).
  batch = {make_stride("left", 1, id, 2.0), make_stride("left", 2, id, 3.0)};
  s.add_strides(batch);
  s.add_strides({});
  EXPECT_EQ(s.next_stride_index("left"), 3u);
  s.add_stride(make_stride("left", 3, id, 4.0));
  EXPECT_EQ(s.stride_count(), 4u);
  EXPECT_EQ(s.integrity_check(), "ok");
}

TEST_F(StoreTest, InvalidStrideWithNonFiniteValuesRoundTrips) {
  Store s(db_);
  const auto id = s.begin_session(0.0, "r", "c", "");
  StoredStride x = make_stride("left", 0, id, 5.0);
  x.valid = false;
  x.reason = "non_finite";
  x.length_m = std::nan("");
  x.t_end_s = INFINITY;
  s.add_stride(x);
  const auto back = s.latest("left");
  ASSERT_TRUE(back);
  EXPECT_FALSE(back->valid);
  EXPECT_EQ(back->reason, "non_finite");
  EXPECT_TRUE(std::isnan(back->length_m));
  EXPECT_EQ(back->t_end_s, INFINITY);
  EXPECT_EQ(raw_sql(db_, "SELECT length_m IS NULL FROM strides"), "1");

  // A newline would break the JSON-lines protocol; an index above 2^63-1 does not fit.
  StoredStride bad = make_stride("left", 1, id, 6.0);
  bad.json += "\n";
  EXPECT_THROW(s.add_stride(bad), StoreError);
  bad = make_stride("left", std::uint64_t{1} << 63, id, 6.0);
  EXPECT_THROW(s.add_stride(bad), StoreError);
  EXPECT_EQ(s.stride_count(), 1u);
}

// The gait events, samples_lost and notes (schema 2) come back as stored; an event not found
// (NaN) is NULL in its column, and so is a stride's samples_lost when not given.
TEST_F(StoreTest, GaitEventsAndNotesRoundTrip) {
  Store s(db_);
  const auto id = s.begin_session(0.0, "r", "c", "");
  StoredStride x = make_stride("left", 0, id, 5.0);
  x.samples_lost = 3;
  x.notes = "gap";
  x.t_pre_ic_s = 1.23;
  x.t_fc_s = 1.9;
  x.t_ic_s = 2.31;
  x.stride_time_s = 1.08;
  x.stance_time_s = 0.67;
  x.swing_time_s = 0.41;
  s.add_stride(x);
  StoredStride y = make_stride("left", 1, id, 6.0);
  y.samples_lost = 0;
  y.t_pre_ic_s = 2.31;
  y.t_ic_s = 3.4;
  y.stride_time_s = 1.09;  // no foot-off found: t_fc_s, stance and swing times unknown
  s.add_stride(y);
  s.add_stride(make_stride("left", 2, id, 7.0));  // nothing known

  const auto back = s.strides(std::string("left"), 0, 10);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[0].samples_lost, std::optional<std::uint32_t>(3));
  EXPECT_EQ(back[0].notes, "gap");
  EXPECT_DOUBLE_EQ(back[0].t_pre_ic_s, 1.23);
  EXPECT_DOUBLE_EQ(back[0].t_fc_s, 1.9);
  EXPECT_DOUBLE_EQ(back[0].t_ic_s, 2.31);
  EXPECT_DOUBLE_EQ(back[0].stride_time_s, 1.08);
  EXPECT_DOUBLE_EQ(back[0].stance_time_s, 0.67);
  EXPECT_DOUBLE_EQ(back[0].swing_time_s, 0.41);
  EXPECT_EQ(back[0].json, x.json);

  EXPECT_EQ(back[1].samples_lost, std::optional<std::uint32_t>(0));
  EXPECT_EQ(back[1].notes, "");
  EXPECT_DOUBLE_EQ(back[1].t_ic_s, 3.4);
  EXPECT_DOUBLE_EQ(back[1].stride_time_s, 1.09);
  EXPECT_TRUE(std::isnan(back[1].t_fc_s));
  EXPECT_TRUE(std::isnan(back[1].stance_time_s));
  EXPECT_TRUE(std::isnan(back[1].swing_time_s));

  EXPECT_FALSE(back[2].samples_lost);
  EXPECT_TRUE(std::isnan(back[2].t_pre_ic_s));
  EXPECT_EQ(s.latest("left")->index, 2u);

  // In plain SQL: NULL for what is not known, the numbers otherwise.
  EXPECT_EQ(raw_sql(db_, "SELECT count(*) FROM strides WHERE t_fc_s IS NULL"), "2");
  EXPECT_EQ(raw_sql(db_, "SELECT count(*) FROM strides WHERE notes IS NULL"), "2");
  EXPECT_EQ(raw_sql(db_, "SELECT samples_lost FROM strides WHERE idx = 0"), "3");
  EXPECT_EQ(raw_sql(db_, "SELECT samples_lost IS NULL FROM strides WHERE idx = 2"), "1");
  EXPECT_EQ(raw_sql(db_, "SELECT notes FROM strides WHERE idx = 0"), "gap");
  EXPECT_EQ(raw_sql(db_,
                    "SELECT round(stance_time_s / stride_time_s, 3) FROM strides WHERE "
                    "idx = 0"),
            "0.62");
}

// A store written by the previous gaitd (schema 1, made here with that version's SQL) opens:
// it is migrated in place to version 2, keeps every session and stride as it was (their
// JSON unchanged; the new columns NULL: not measured then), takes new strides with their
// events, and ends with the same schema as a store created new.
TEST_F(StoreTest, MigratesAVersion1StoreKeepingEveryStride) {
  ASSERT_EQ(raw_exec(db_, kOldSchemaV1), "");
  ASSERT_EQ(raw_exec(db_,
                     "INSERT INTO sessions (started_unix_s, ended_unix_s, end_state, release, "
                     "config_path, config_text) VALUES (1000.0, 1100.0, 'clean', '0.4.0', "
                     "'/etc/gaitd/gaitd.toml', '[daemon]'), (2000.0, NULL, 'running', '0.4.0', "
                     "'/etc/gaitd/gaitd.toml', '[daemon]');"),
            "");
  struct Old {
    std::string device;
    std::uint64_t index;
    std::int64_t session;
    double time;
    bool valid;
  };
  const std::vector<Old> old = {{"left_foot", 0, 1, 1001.0, true},
                                {"right_foot", 0, 1, 1001.5, true},
                                {"left_foot", 1, 1, 1002.0, false},
                                {"left_foot", 2, 2, 2001.0, true},
                                {"right_foot", 1, 2, 2001.5, true}};
  for (const Old& o : old) {
    const std::string sql =
        "INSERT INTO strides (device, idx, session, time_unix_s, t_start_s, t_end_s, length_m, "
        "valid, reason, json) VALUES ('" +
        o.device + "', " + std::to_string(o.index) + ", " + std::to_string(o.session) + ", " +
        std::to_string(o.time) + ", 1.25, 2.35, " + (o.valid ? "1.4321" : "NULL") + ", " +
        (o.valid ? "1, NULL" : "0, 'too_long'") + ", '" +
        old_stride_line(o.device, o.index, o.valid) + "');";
    ASSERT_EQ(raw_exec(db_, sql), "") << sql;
  }
  ASSERT_EQ(raw_sql(db_, "PRAGMA user_version"), "1");

  {
    Store s(db_);
    EXPECT_EQ(raw_sql(db_, "PRAGMA user_version"), "2");
    EXPECT_EQ(s.stride_count(), old.size());
    const auto all = s.strides(std::nullopt, 0, 100);
    ASSERT_EQ(all.size(), old.size());
    for (std::size_t i = 0; i < old.size(); ++i) {  // the order of time_unix_s
      SCOPED_TRACE(i);
      EXPECT_EQ(all[i].device, old[i].device);
      EXPECT_EQ(all[i].index, old[i].index);
      EXPECT_EQ(all[i].session, old[i].session);
      EXPECT_DOUBLE_EQ(all[i].time_unix_s, old[i].time);
      EXPECT_EQ(all[i].valid, old[i].valid);
      EXPECT_EQ(all[i].reason, old[i].valid ? "" : "too_long");
      EXPECT_EQ(all[i].json, old_stride_line(old[i].device, old[i].index, old[i].valid));
      EXPECT_EQ(std::isnan(all[i].length_m), !old[i].valid);
      EXPECT_FALSE(all[i].samples_lost);
      EXPECT_EQ(all[i].notes, "");
      for (double t : {all[i].t_pre_ic_s, all[i].t_fc_s, all[i].t_ic_s, all[i].stride_time_s,
                       all[i].stance_time_s, all[i].swing_time_s})
        EXPECT_TRUE(std::isnan(t));
    }
    EXPECT_EQ(s.next_stride_index("left_foot"), 3u);
    EXPECT_EQ(s.next_stride_index("right_foot"), 2u);
    const auto sessions = s.sessions();
    ASSERT_EQ(sessions.size(), 2u);
    EXPECT_EQ(sessions[0].end_state, "clean");
    EXPECT_EQ(sessions[0].strides, 3u);
    EXPECT_EQ(sessions[1].end_state, "running");
    EXPECT_EQ(s.session_config(1), "[daemon]");

    // The next daemon run: its session and a stride with its events.
    const auto id = s.begin_session(3000.0, "0.5.0", "/etc/gaitd/gaitd.toml", "");
    EXPECT_EQ(s.sessions()[1].end_state, "unclean");
    StoredStride x = make_stride("left_foot", s.next_stride_index("left_foot"), id, 3001.0);
    x.samples_lost = 0;
    x.t_pre_ic_s = 4.2;
    x.t_fc_s = 4.9;
    x.stance_time_s = 0.7;
    s.add_stride(x);
    const auto last = s.latest("left_foot");
    ASSERT_TRUE(last);
    EXPECT_EQ(last->index, 3u);
    EXPECT_DOUBLE_EQ(last->stance_time_s, 0.7);
    EXPECT_EQ(last->samples_lost, std::optional<std::uint32_t>(0));
    EXPECT_EQ(s.integrity_check(), "ok");
  }

  // Opened again: already version 2, nothing to do; all six strides there.
  {
    Store s(db_);
    EXPECT_EQ(s.stride_count(), old.size() + 1);
    EXPECT_EQ(raw_sql(db_, "PRAGMA user_version"), "2");
  }

  // One schema, whichever way the file got it.
  const fs::path fresh = dir_ / "fresh.db";
  { Store s(fresh); }
  for (const char* q : {"SELECT sql FROM sqlite_schema WHERE name = 'strides'",
                        "SELECT group_concat(name || ' ' || type, ', ') FROM "
                        "pragma_table_info('strides')",
                        "SELECT group_concat(name, ', ') FROM sqlite_schema"}) {
    EXPECT_EQ(raw_sql(db_, q), raw_sql(fresh, q)) << q;
  }
  EXPECT_EQ(raw_sql(fresh,
                    "SELECT group_concat(name, ',') FROM pragma_table_info('strides') "
                    "WHERE cid >= 11"),
            "samples_lost,notes,t_pre_ic_s,t_fc_s,t_ic_s,stride_time_s,stance_time_s,"
            "swing_time_s");
}

// A migration that fails part-way (here: a version-1 file that somebody gave a column of the
// same name) changes nothing: the file stays version 1 with its strides, and the message
// says why.
TEST_F(StoreTest, FailedMigrationLeavesTheStoreAsItWas) {
  ASSERT_EQ(raw_exec(db_, kOldSchemaV1), "");
  ASSERT_EQ(raw_exec(db_,
                     "INSERT INTO sessions (started_unix_s, release, config_path, "
                     "config_text) VALUES (1.0, '0.4.0', 'c', '');"
                     "INSERT INTO strides (device, idx, session, time_unix_s, valid, json) "
                     "VALUES ('left', 0, 1, 2.0, 1, '{}');"
                     "ALTER TABLE strides ADD COLUMN t_fc_s REAL;"),
            "");
  try {
    Store s(db_);
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr(db_.string()));
    EXPECT_THAT(e.what(), HasSubstr("cannot migrate the schema to version 2"));
    EXPECT_THAT(e.what(), HasSubstr("duplicate column name: t_fc_s"));
  }
  EXPECT_EQ(raw_sql(db_, "PRAGMA user_version"), "1");
  EXPECT_EQ(raw_sql(db_,
                    "SELECT count(*) FROM pragma_table_info('strides') WHERE name = "
                    "'samples_lost'"),
            "0");
  EXPECT_EQ(raw_sql(db_, "SELECT count(*) FROM strides"), "1");
}

// ── The writer thread ───────────────────────────────────────────────────────────────────

// Strides submitted from the io_context's thread are committed by the writer's thread, and
// each done handler runs on the io_context after its commit, in submission order; strides
// submitted together share a transaction.
TEST_F(StoreTest, WriterCommitsThenRunsTheHandlersInOrder) {
  boost::asio::io_context io;
  std::int64_t session = 0;
  {
    Store st(db_);
    session = st.begin_session(1.0e9, "t", "c", "");
  }
  Store reader(db_);
  std::vector<std::uint64_t> done;
  std::vector<std::uint64_t> stored_when_done;  // strides in the store as each handler ran
  {
    StoreWriter w(io, db_);
    constexpr int kStrides = 200;
    for (int i = 0; i < kStrides; ++i) {
      w.submit(make_stride("left_foot", static_cast<std::uint64_t>(i), session, 1.0e9 + i),
               [&, i](const StoreError* e) {
                 EXPECT_EQ(e, nullptr) << e->what();
                 done.push_back(static_cast<std::uint64_t>(i));
                 stored_when_done.push_back(reader.stride_count());
               });
    }
    EXPECT_TRUE(done.empty());  // never from inside submit()
    // The handlers are posted from the writer's thread: keep run_one() waiting for them.
    auto guard = boost::asio::make_work_guard(io);
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (done.size() < kStrides && std::chrono::steady_clock::now() < give_up)
      io.run_one_for(std::chrono::milliseconds(100));
    ASSERT_EQ(done.size(), static_cast<std::size_t>(kStrides));
    EXPECT_LT(w.commits(), static_cast<std::uint64_t>(kStrides));  // batched
    EXPECT_GE(w.commits(), 1u);
  }
  for (std::size_t i = 0; i < done.size(); ++i) {
    EXPECT_EQ(done[i], i);
    // Persisted before announced: the handler of stride i sees it (and those before) stored.
    EXPECT_GT(stored_when_done[i], i);
  }
  EXPECT_EQ(indices(reader.strides("left_foot", 0, 1000)).size(), 200u);
}

// A bad stride in a batch (a duplicate index) fails alone: the others are stored, and its
// handler gets the error.
TEST_F(StoreTest, WriterIsolatesABadStrideInABatch) {
  boost::asio::io_context io;
  std::int64_t session = 0;
  {
    Store st(db_);
    session = st.begin_session(1.0e9, "t", "c", "");
    st.add_stride(make_stride("left_foot", 5, session, 1.0e9));
  }
  std::vector<std::string> results;
  {
    StoreWriter w(io, db_);
    for (std::uint64_t i : {3u, 4u, 5u, 6u}) {
      w.submit(make_stride("left_foot", i, session, 1.0e9 + static_cast<double>(i)),
               [&results, i](const StoreError* e) {
                 results.push_back(std::to_string(i) + (e ? " error" : " ok"));
               });
    }
    w.flush();  // blocks until committed, then runs the handlers here
    EXPECT_EQ(results, (std::vector<std::string>{"3 ok", "4 ok", "5 error", "6 ok"}));
    io.poll();  // the posted delivery finds nothing left to run
    EXPECT_EQ(results.size(), 4u);
  }
  Store reader(db_);
  EXPECT_EQ(indices(reader.strides("left_foot", 0, 100)), (std::vector<std::uint64_t>{3, 4, 5, 6}));
}

// Destroyed with strides queued: they are committed (the handlers are not run).
TEST_F(StoreTest, WriterCommitsWhatIsQueuedWhenDestroyed) {
  std::int64_t session = 0;
  {
    Store st(db_);
    session = st.begin_session(1.0e9, "t", "c", "");
  }
  bool ran = false;
  {
    boost::asio::io_context io;
    StoreWriter w(io, db_);
    for (std::uint64_t i = 0; i < 50; ++i)
      w.submit(make_stride("right_foot", i, session, 1.0e9),
               [&ran](const StoreError*) { ran = true; });
  }
  EXPECT_FALSE(ran);
  Store reader(db_);
  EXPECT_EQ(reader.stride_count(), 50u);
}

TEST_F(StoreTest, PruneKeepsEachDevicesLatest) {
  Store s(db_);
  const auto id = s.begin_session(0.0, "r", "c", "");
  for (std::uint64_t i = 0; i < 4; ++i)
    s.add_stride(make_stride("left", i, id, 10.0 + static_cast<double>(i)));
  s.add_stride(make_stride("right", 0, id, 1.0));
  // Everything is older than t = 100, but each device keeps its latest stride.
  EXPECT_EQ(s.prune_strides_before(100.0), 3u);
  EXPECT_EQ(s.stride_count(), 2u);
  EXPECT_EQ(s.next_stride_index("left"), 4u);
  EXPECT_EQ(s.next_stride_index("right"), 1u);
  EXPECT_EQ(s.prune_strides_before(100.0), 0u);
  EXPECT_EQ(s.sessions().at(0).strides, 2u);
}

TEST_F(StoreTest, IntegrityCheckOk) {
  Store s(db_);
  EXPECT_EQ(s.integrity_check(), "ok");
  const auto id = s.begin_session(0.0, "r", "c", "");
  for (std::uint64_t i = 0; i < 20; ++i)
    s.add_stride(make_stride("left", i, id, static_cast<double>(i)));
  EXPECT_EQ(s.integrity_check(), "ok");
}

TEST_F(StoreTest, MissingDirectoryNamesThePath) {
  const fs::path db = dir_ / "no-such-dir" / "gaitd.db";
  try {
    Store s(db);
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr(db.string()));
    EXPECT_THAT(e.what(), HasSubstr("does not exist"));
  }
  EXPECT_FALSE(fs::exists(dir_ / "no-such-dir"));
}

TEST_F(StoreTest, OtherFilesRefused) {
  { std::ofstream(db_) << "time_s,gyro_x\n0,1\n"; }
  try {
    Store s(db_);
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr(db_.string()));
    EXPECT_THAT(e.what(), HasSubstr("not a database"));
  }

  // Another application's SQLite database is left alone.
  const fs::path other = dir_ / "other.db";
  raw_sql(other, "CREATE TABLE t (x)");
  try {
    Store s(other);
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr(other.string()));
    EXPECT_THAT(e.what(), HasSubstr("not a gaitd store"));
  }
  EXPECT_EQ(raw_sql(other, "SELECT count(*) FROM sqlite_schema"), "1");

  // A store written by a newer gaitd.
  const fs::path newer = dir_ / "newer.db";
  { Store s(newer); }
  raw_sql(newer, "PRAGMA user_version = 99");
  try {
    Store s(newer);
    ADD_FAILURE() << "no exception";
  } catch (const StoreError& e) {
    EXPECT_THAT(e.what(), HasSubstr("schema version 99 is newer"));
  }
}

// Reads 8-byte stride indices from fd into out until `want` have arrived (want = 0: until
// end of file). Returns false on a timeout or an early end of file.
bool read_indices(int fd, std::size_t want, std::vector<std::uint64_t>& out, std::string& buf) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (want == 0 || out.size() < want) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0)
      return false;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0)
      continue;
    char chunk[512];
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0)
      return want == 0;
    buf.append(chunk, static_cast<std::size_t>(n));
    while (buf.size() >= sizeof(std::uint64_t)) {
      std::uint64_t v = 0;
      std::memcpy(&v, buf.data(), sizeof v);
      buf.erase(0, sizeof v);
      out.push_back(v);
    }
  }
  return true;
}

// A child stores strides in a loop and "announces" each one (writes its index to a pipe)
// after add_stride returns; it is killed with SIGKILL mid-way. Every announced stride must be
// in the store, with no gaps, and the database must be intact.
TEST_F(StoreTest, KillNineLosesNoAnnouncedStride) {
  { Store create(db_); }
  const std::size_t kill_after[] = {1, 8, 20, 35, 50};
  std::uint64_t next = 0;
  for (const std::size_t want : kill_after) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      try {
        Store s(db_);
        const auto id = s.begin_session(0.0, "crash-test", "", "");
        for (std::uint64_t i = s.next_stride_index("left");; ++i) {
          s.add_stride(make_stride("left", i, id, static_cast<double>(i)));
          if (::write(fds[1], &i, sizeof i) != static_cast<ssize_t>(sizeof i))
            ::_exit(3);
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "child: %s\n", e.what());
      }
      ::_exit(2);
    }
    ::close(fds[1]);
    std::vector<std::uint64_t> seen;
    std::string buf;
    const bool got = read_indices(fds[0], want, seen, buf);
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(got) << "the child announced " << seen.size() << " of " << want << " strides";
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "status " << status;
    EXPECT_TRUE(read_indices(fds[0], 0, seen, buf));  // what it announced before dying
    ::close(fds[0]);
    ASSERT_GE(seen.size(), want);

    Store s(db_);
    ASSERT_EQ(s.integrity_check(), "ok");
    EXPECT_EQ(seen.front(), next);  // the child continued the index
    for (std::size_t k = 1; k < seen.size(); ++k)
      ASSERT_EQ(seen[k], seen[k - 1] + 1);
    const auto stored = s.strides(std::string("left"), 0, SIZE_MAX);
    // Every announced stride is there; at most the one being stored when killed is extra.
    ASSERT_GE(stored.size(), seen.back() + 1);
    ASSERT_LE(stored.size(), seen.back() + 2);
    for (std::size_t k = 0; k < stored.size(); ++k) {
      ASSERT_EQ(stored[k].index, k);
      ASSERT_EQ(stored[k].json, stride_line("left", k, stored[k].session));
    }
    next = s.next_stride_index("left");
  }
  Store s(db_);
  s.begin_session(1.0, "after", "", "");
  const auto sessions = s.sessions();
  ASSERT_EQ(sessions.size(), std::size(kill_after) + 1);
  for (std::size_t k = 0; k + 1 < sessions.size(); ++k)
    EXPECT_EQ(sessions[k].end_state, "unclean");
  EXPECT_EQ(sessions.back().end_state, "running");
}

}  // namespace
}  // namespace gaitd::daemon
