// gaitctl's output: the daemon's objects (proto/client-protocol.md) as text for people, and
// what each line from the daemon means for the running command (print, count, exit). No I/O
// here, so that all of it is unit-tested (tests/daemon/test_gaitctl_format.cpp).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gaitd/proto/client_protocol.hpp"

namespace gaitd::ctl {

using Json = proto::client::Json;

struct FormatOptions {
  bool utc = false;   // times in UTC, else in the local time zone
  bool date = false;  // "2026-12-13 16:50:14.123" instead of "16:50:14.123"
};

// The object's "time" (ISO-8601 UTC) as "HH:MM:SS.mmm" (with the date if asked); "-" when
// absent or malformed.
std::string clock_time(const Json& obj, const FormatOptions& opt);

// Columns padded to the widest cell; right-aligned where right[i] (missing = left). Every
// line ends in "\n"; the last column is not padded.
std::string table(const std::vector<std::string>& header,
                  const std::vector<std::vector<std::string>>& rows,
                  const std::vector<bool>& right = {});

// Watch output: the header, then one row per STRIDE, fixed widths (rows arrive one by one).
std::string stride_header(const FormatOptions& opt);
std::string stride_row(const Json& stride, const FormatOptions& opt);
std::string att_row(const Json& att, const FormatOptions& opt);      // one compact line
std::string early_row(const Json& early, const FormatOptions& opt);  // an EARLY in the table
std::string device_line(const Json& device);                         // a DEVICE, one line
std::string version_text(const Json& version);
std::string watch_text(const Json& watch);
std::string dropped_text(const Json& dropped);

// One-shot replies.
std::string devices_table(const Json& devices);
std::string status_text(const Json& status, const FormatOptions& opt);
std::string strides_text(const Json& reply, const FormatOptions& opt);
std::string poll_text(const Json& poll, const FormatOptions& opt);

// What one line from gaitd does: text for stdout / stderr, and the exit status once the
// command is finished.
struct Step {
  std::string out;
  std::string err;
  std::optional<int> exit_code;
};

// gaitctl watch: prints every object, stops after max_data STRIDE/ATT objects (0 = no limit),
// on SHUTDOWN (exit 0) or on ERROR (exit 1).
class WatchPrinter {
 public:
  WatchPrinter(std::uint64_t max_data, bool json, FormatOptions opt)
      : max_data_(max_data), json_(json), opt_(opt) {}
  Step feed(std::string_view line);
  std::uint64_t data_count() const { return data_; }

 private:
  std::uint64_t max_data_;
  bool json_;
  FormatOptions opt_;
  std::uint64_t data_ = 0;
  bool header_done_ = false;
};

// A one-shot command: waits for the reply object of class `reply_class` (VERSION, STATUS,
// DEVICES, STRIDES, POLL), prints it and exits 0; ERROR or SHUTDOWN exit 1.
class ReplyPrinter {
 public:
  ReplyPrinter(std::string reply_class, bool json, FormatOptions opt)
      : reply_class_(std::move(reply_class)), json_(json), opt_(opt) {}
  Step feed(std::string_view line);

 private:
  std::string reply_class_;
  bool json_;
  FormatOptions opt_;
};

// "1h 02m 03s" / "4m 05s" / "12.3 s".
std::string duration_text(double seconds);

}  // namespace gaitd::ctl
