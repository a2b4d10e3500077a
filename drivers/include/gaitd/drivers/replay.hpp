// Replay of recordings through the io_context, paced in real time (or faster, or as fast as
// possible), so that recorded data takes the same path as live data.
//
//   CsvReplay      the offline CSV (docs/offline-csv.md) -> est::RawSample
//   CandumpReplay  candump -L logs (proto/candump-log.md) -> proto::CandumpRecord (frames,
//                  for the CAN decoders)
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <exception>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/estimator/types.hpp"
#include "gaitd/proto/candump_log.hpp"

namespace gaitd::drivers {

struct ReplaySettings {
  double speed = 1.0;  // 1 = real time, 2 = twice as fast, 0 = as fast as possible
};

struct ReplayCounters {
  std::uint64_t items = 0;  // samples or frames delivered
  bool finished = false;    // the end of the file was reached (or an error ended it)
};

// Paces items from next() by their time stamps (time_of) and hands them to deliver().
// done() runs once at the end, with the exception that ended the replay, if any (a malformed
// line, an unreadable file). Never throws into the io_context.
template <class Item>
class PacedReplay {
 public:
  using Next = std::function<bool(Item&)>;
  using TimeOf = std::function<double(const Item&)>;
  using Deliver = std::function<void(const Item&)>;
  using Done = std::function<void(std::exception_ptr)>;

  PacedReplay(boost::asio::io_context& io, ReplaySettings s, Next next, TimeOf time_of,
              Deliver deliver, Done done)
      : io_(io),
        timer_(io),
        s_(s),
        next_(std::move(next)),
        time_of_(std::move(time_of)),
        deliver_(std::move(deliver)),
        done_(std::move(done)) {}
  ~PacedReplay() { stop(); }
  PacedReplay(const PacedReplay&) = delete;
  PacedReplay& operator=(const PacedReplay&) = delete;

  void start() {
    running_ = true;
    boost::asio::post(io_, [this, alive = std::weak_ptr<int>(alive_)] {
      if (!alive.expired())
        pump();
    });
  }
  void stop() {
    running_ = false;
    timer_.cancel();
  }
  const ReplayCounters& counters() const { return counters_; }

 private:
  using Clock = std::chrono::steady_clock;

  // Delivers what is due (at most a batch, so other handlers get their turn), then waits.
  void pump() {
    try {
      for (int batch = 0; running_ && batch < 256; ++batch) {
        if (!pending_) {
          Item it;
          if (!next_(it)) {
            finish(nullptr);
            return;
          }
          pending_ = std::move(it);
        }
        if (s_.speed > 0.0) {
          const double t = time_of_(*pending_);
          if (!started_) {
            t0_ = t;
            wall0_ = Clock::now();
            started_ = true;
          }
          const auto due = wall0_ + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>((t - t0_) / s_.speed));
          if (due > Clock::now()) {
            timer_.expires_at(due);
            timer_.async_wait(
                [this, alive = std::weak_ptr<int>(alive_)](const boost::system::error_code& ec) {
                  if (!alive.expired() && !ec && running_)
                    pump();
                });
            return;
          }
        }
        ++counters_.items;
        deliver_(*pending_);
        pending_.reset();
      }
    } catch (...) {
      finish(std::current_exception());
      return;
    }
    if (running_) {
      boost::asio::post(io_, [this, alive = std::weak_ptr<int>(alive_)] {
        if (!alive.expired() && running_)
          pump();
      });
    }
  }

  void finish(std::exception_ptr e) {
    running_ = false;
    counters_.finished = true;
    if (done_)
      done_(e);
  }

  boost::asio::io_context& io_;
  boost::asio::steady_timer timer_;
  ReplaySettings s_;
  Next next_;
  TimeOf time_of_;
  Deliver deliver_;
  Done done_;
  std::optional<Item> pending_;
  bool running_ = false;
  bool started_ = false;
  double t0_ = 0.0;
  Clock::time_point wall0_{};
  ReplayCounters counters_;
  std::shared_ptr<int> alive_ = std::make_shared<int>(0);
};

// Opens path for reading; throws proto::InputError naming it when it cannot.
std::unique_ptr<std::ifstream> open_recording(const std::string& path);

// The offline CSV, paced by its time stamps.
class CsvReplay {
 public:
  CsvReplay(boost::asio::io_context& io, const std::string& path, const CsvReaderSettings& csv,
            ReplaySettings s, std::function<void(const est::RawSample&)> on_sample,
            std::function<void(std::exception_ptr)> on_done);
  void start() { replay_.start(); }
  void stop() { replay_.stop(); }
  const ReplayCounters& counters() const { return replay_.counters(); }

 private:
  std::unique_ptr<std::ifstream> file_;
  CsvSampleReader reader_;
  PacedReplay<est::RawSample> replay_;
};

// A candump -L log, paced by its time stamps.
class CandumpReplay {
 public:
  CandumpReplay(boost::asio::io_context& io, const std::string& path, ReplaySettings s,
                std::function<void(const proto::CandumpRecord&)> on_frame,
                std::function<void(std::exception_ptr)> on_done);
  void start() { replay_.start(); }
  void stop() { replay_.stop(); }
  const ReplayCounters& counters() const { return replay_.counters(); }

 private:
  std::unique_ptr<std::ifstream> file_;
  proto::CandumpReader reader_;
  PacedReplay<proto::CandumpRecord> replay_;
};

}  // namespace gaitd::drivers
