#include "store_writer.hpp"

#include <utility>

#include <boost/asio/post.hpp>

namespace gaitd::daemon {

StoreWriter::StoreWriter(boost::asio::io_context& io, const std::filesystem::path& db)
    : io_(io), store_(std::make_unique<Store>(db)), thread_([this] { run(); }) {}

StoreWriter::~StoreWriter() {
  {
    std::lock_guard lock(m_);
    stop_ = true;
  }
  work_cv_.notify_one();
  thread_.join();  // the thread commits what is queued before it stops
  life_.reset();
}

void StoreWriter::submit(StoredStride stride, Done done) {
  {
    std::lock_guard lock(m_);
    queue_.push_back({std::move(stride), std::move(done)});
  }
  work_cv_.notify_one();
}

void StoreWriter::flush() {
  std::deque<Finished> done;
  {
    std::unique_lock lock(m_);
    idle_cv_.wait(lock, [this] { return queue_.empty() && !busy_; });
    done.swap(finished_);
  }
  for (Finished& f : done)
    f.done(f.error ? &*f.error : nullptr);
}

std::uint64_t StoreWriter::commits() const {
  std::lock_guard lock(m_);
  return commits_;
}

void StoreWriter::run() {
  std::unique_lock lock(m_);
  while (true) {
    work_cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
    if (queue_.empty())
      return;  // stop_, and nothing left to commit
    std::vector<Item> batch(std::make_move_iterator(queue_.begin()),
                            std::make_move_iterator(queue_.end()));
    queue_.clear();
    busy_ = true;
    lock.unlock();
    std::vector<Finished> done = commit(batch);
    lock.lock();
    for (Finished& f : done)
      finished_.push_back(std::move(f));
    busy_ = false;
    ++commits_;
    idle_cv_.notify_all();
    boost::asio::post(io_, [this, life = std::weak_ptr<int>(life_)] {
      if (!life.expired())
        deliver();
    });
  }
}

// One transaction for the batch. If it fails, each stride on its own, so that one bad stride
// (a duplicate index, say) does not keep the others out.
std::vector<StoreWriter::Finished> StoreWriter::commit(std::vector<Item>& batch) {
  std::vector<Finished> done;
  done.reserve(batch.size());
  std::vector<StoredStride> strides;
  strides.reserve(batch.size());
  for (Item& it : batch)
    strides.push_back(std::move(it.stride));
  try {
    store_->add_strides(strides);
    for (Item& it : batch)
      done.push_back({std::move(it.done), std::nullopt});
    return done;
  } catch (const StoreError& e) {
    if (batch.size() == 1) {
      done.push_back({std::move(batch[0].done), e});
      return done;
    }
  }
  for (std::size_t i = 0; i < batch.size(); ++i) {
    try {
      store_->add_stride(strides[i]);
      done.push_back({std::move(batch[i].done), std::nullopt});
    } catch (const StoreError& e) {
      done.push_back({std::move(batch[i].done), e});
    }
  }
  return done;
}

void StoreWriter::deliver() {
  std::deque<Finished> done;
  {
    std::lock_guard lock(m_);
    done.swap(finished_);
  }
  for (Finished& f : done)
    f.done(f.error ? &*f.error : nullptr);
}

}  // namespace gaitd::daemon
