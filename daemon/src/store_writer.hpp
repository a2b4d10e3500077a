// Commits strides on a thread of its own, so that the fsync of each commit (docs/store.md:
// about 4 ms on the development host, tens of milliseconds on an SD card) does not hold up
// the daemon's io_context: the samples of every sensor keep flowing while a stride is made
// durable, and a CAN socket's queue does not fill meanwhile.
//
// "Persisted before announced" holds: a stride's done handler runs on the io_context only
// after the transaction holding it has committed, and the daemon announces the stride from
// there. Strides submitted while a commit is under way go into the next transaction together
// (one fsync for the batch). Done handlers run in submission order.
//
// The writer has its own SQLite connection (a Store on the same file, used only by its
// thread); the daemon's connection keeps serving reads, and sees a stride once it has been
// committed, that is before it is announced.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "store.hpp"

namespace gaitd::daemon {

class StoreWriter {
 public:
  // error: nullptr when the stride is stored (committed), else why it is not.
  using Done = std::function<void(const StoreError* error)>;

  // Opens its own connection to the store at db (throws StoreError) and starts its thread.
  StoreWriter(boost::asio::io_context& io, const std::filesystem::path& db);
  // Commits what was submitted and stops the thread. Handlers not run by then are dropped
  // (what they would have announced is in the store).
  ~StoreWriter();
  StoreWriter(const StoreWriter&) = delete;
  StoreWriter& operator=(const StoreWriter&) = delete;

  // From the io_context's thread. done runs there, once, after the commit (or the failure).
  void submit(StoredStride stride, Done done);
  // Blocks until everything submitted so far is committed or has failed, then runs the done
  // handlers still pending, here and in order (for a clean stop: announce, then SHUTDOWN).
  void flush();
  // Batches handled so far (a batch is one transaction, or one per stride when it failed).
  std::uint64_t commits() const;

 private:
  struct Item {
    StoredStride stride;
    Done done;
  };
  struct Finished {
    Done done;
    std::optional<StoreError> error;
  };
  void run();
  std::vector<Finished> commit(std::vector<Item>& batch);
  void deliver();  // on the io_context: runs the finished handlers, in order

  boost::asio::io_context& io_;
  std::unique_ptr<Store> store_;  // used by the thread only

  mutable std::mutex m_;
  std::condition_variable work_cv_;  // the thread waits for items or stop_
  std::condition_variable idle_cv_;  // flush() waits for the queue to be done
  std::deque<Item> queue_;           // submitted, not taken yet
  std::deque<Finished> finished_;    // committed or failed, handler not run yet
  bool busy_ = false;                // the thread holds a batch
  bool stop_ = false;
  std::uint64_t commits_ = 0;

  // Posted handlers hold a weak_ptr to this: after the writer is gone they do nothing.
  std::shared_ptr<int> life_ = std::make_shared<int>(0);
  std::thread thread_;  // last: started once the members above exist
};

}  // namespace gaitd::daemon
