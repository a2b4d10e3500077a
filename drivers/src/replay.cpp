#include "gaitd/drivers/replay.hpp"

#include "gaitd/proto/errors.hpp"

namespace gaitd::drivers {

std::unique_ptr<std::ifstream> open_recording(const std::string& path) {
  auto f = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*f)
    throw proto::InputError(path, 0, "cannot open the file for reading");
  return f;
}

CsvReplay::CsvReplay(boost::asio::io_context& io, const std::string& path,
                     const CsvReaderSettings& csv, ReplaySettings s,
                     std::function<void(const est::RawSample&)> on_sample,
                     std::function<void(std::exception_ptr)> on_done)
    : file_(open_recording(path)),
      reader_(*file_, path, csv),
      replay_(
          io, s, [this](est::RawSample& out) { return reader_.next(out); },
          [](const est::RawSample& r) { return r.t_s; }, std::move(on_sample), std::move(on_done)) {
}

CandumpReplay::CandumpReplay(boost::asio::io_context& io, const std::string& path, ReplaySettings s,
                             std::function<void(const proto::CandumpRecord&)> on_frame,
                             std::function<void(std::exception_ptr)> on_done)
    : file_(open_recording(path)),
      reader_(*file_, path),
      replay_(
          io, s, [this](proto::CandumpRecord& out) { return reader_.next(out); },
          [](const proto::CandumpRecord& r) { return r.frame.t_s; }, std::move(on_frame),
          std::move(on_done)) {}

}  // namespace gaitd::drivers
