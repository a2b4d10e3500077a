// gaitctl: the command-line client of gaitd (proto/client-protocol.md), in the habits of
// gpspipe: `gaitctl watch` streams strides, the other commands ask once and print the reply.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "gaitctl_format.hpp"
#include "gaitctl_socket.hpp"
#include "gaitd/proto/client_protocol.hpp"

#ifndef GAITCTL_RELEASE
#define GAITCTL_RELEASE "unknown"
#endif

namespace {

namespace client = gaitd::proto::client;
using gaitd::ctl::LineSocket;
using gaitd::ctl::Step;

constexpr double kDefaultReplyTimeoutS = 10.0;

const char* const kDescription =
    "gaitctl: talk to gaitd, the stride length and foot orientation daemon, over its Unix\n"
    "socket (JSON lines, proto/client-protocol.md). `watch` streams strides (and with\n"
    "--attitude the foot's orientation) as they are computed, like gpspipe; the other\n"
    "commands ask once and print the reply.";

const char* const kFooter =
    "What the commands print:\n"
    "  watch     stream STRIDE (and ATT) objects until -n objects or -x seconds, or gaitd\n"
    "            stops. Text: one row per stride: time, device, index, length m, duration\n"
    "            s, stance and swing s (from the foot's contact: IC to FC, FC to IC; - when\n"
    "            not found), speed m/s, heading change deg, foot clearance cm, valid or the\n"
    "            reason, and [gap, N samples lost] for a stride with a bridged gap.\n"
    "  status    daemon health: release, uptime, clients, store, per-sensor counters\n"
    "  devices   the configured sensors: state, link, rate, temperature, calibration range;\n"
    "            below them, a sensor's notice (e.g. no foot-flat found while it moves)\n"
    "  strides   stored strides from index --since on, at most --limit (1..1000)\n"
    "  poll      the latest stride and attitude of every sensor\n"
    "  version   gaitd's release and protocol version\n"
    "\n"
    "Examples:\n"
    "  gaitctl watch                             strides of all sensors, until Ctrl-C\n"
    "  gaitctl -n 10 watch --device left_foot    ten strides of one foot, then exit\n"
    "  gaitctl -x 60 --json watch > walk.jsonl   one minute of raw JSON lines\n"
    "  gaitctl watch --attitude --rate 5         strides and the orientation at 5 Hz\n"
    "  gaitctl strides --since 100 --limit 20 --device right_foot\n"
    "  gaitctl --socket /tmp/gaitd.sock status   another socket ($GAITD_SOCKET too)\n"
    "  socat - UNIX-CONNECT:/run/gaitd/gaitd.sock   the raw protocol, typed by hand\n"
    "\n"
    "Times are the local time of day (--utc for UTC); --json prints the daemon's lines as\n"
    "they come (in watch: every object, VERSION, DEVICES and WATCH included).\n"
    "\n"
    "Environment: GAITD_SOCKET  the socket when --socket is not given\n"
    "             (default /run/gaitd/gaitd.sock)\n"
    "Exit status: 0 done (watch: -n or -x reached, or gaitd stopped with SHUTDOWN);\n"
    "             1 cannot connect, an ERROR from gaitd, no reply, the connection lost;\n"
    "             2 a problem with the command line.";

std::string default_socket() {
  const char* env = std::getenv("GAITD_SOCKET");
  return env != nullptr && *env != '\0' ? env : "/run/gaitd/gaitd.sock";
}

void emit(const Step& step, bool flush) {
  if (!step.out.empty())
    std::fwrite(step.out.data(), 1, step.out.size(), stdout);
  if (flush || step.exit_code)
    std::fflush(stdout);
  if (!step.err.empty())
    std::fwrite(step.err.data(), 1, step.err.size(), stderr);
}

// Sends the request, then feeds every line to printer until it has an exit status.
template <typename Printer>
int run(const std::string& path, const client::Request& request, Printer& printer, double seconds,
        bool is_watch) {
  LineSocket sock;
  std::string err;
  if (!sock.connect(path, err)) {
    std::fprintf(stderr, "gaitctl: cannot connect to %s: %s (is gaitd running?)\n", path.c_str(),
                 err.c_str());
    return 1;
  }
  if (!sock.send_all(client::request_text(request) + "\n", err)) {
    std::fprintf(stderr, "gaitctl: cannot send to %s: %s\n", path.c_str(), err.c_str());
    return 1;
  }
  const double limit_s = seconds > 0 ? seconds : (is_watch ? 3.0e9 : kDefaultReplyTimeoutS);
  const auto deadline =
      LineSocket::Clock::now() + std::chrono::duration_cast<LineSocket::Clock::duration>(
                                     std::chrono::duration<double>(limit_s));
  std::string line;
  while (true) {
    switch (sock.read_line(line, deadline, err)) {
      case LineSocket::Read::kLine: {
        const Step step = printer.feed(line);
        emit(step, is_watch);
        if (step.exit_code)
          return *step.exit_code;
        break;
      }
      case LineSocket::Read::kTimeout:
        if (is_watch)
          return 0;  // -x elapsed
        std::fprintf(stderr, "gaitctl: no reply from gaitd within %g s\n", limit_s);
        return 1;
      case LineSocket::Read::kEof:
        std::fprintf(stderr, "gaitctl: gaitd closed the connection\n");
        return 1;
      case LineSocket::Read::kError:
        std::fprintf(stderr, "gaitctl: reading from %s: %s\n", path.c_str(), err.c_str());
        return 1;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kDescription, "gaitctl"};
  app.footer(kFooter);
  app.get_formatter()->column_width(30);
  app.set_version_flag("--version", std::string("gaitctl ") + GAITCTL_RELEASE + ", protocol " +
                                        std::to_string(client::kProtoMajor) + "." +
                                        std::to_string(client::kProtoMinor));
  app.require_subcommand(1, 1);
  app.fallthrough();

  std::string socket_path = default_socket();
  std::uint64_t max_objects = 0;
  double seconds = 0;
  bool json = false;
  bool utc = false;
  app.add_option("--socket", socket_path,
                 "gaitd's socket ($GAITD_SOCKET, else /run/gaitd/gaitd.sock)")
      ->type_name("PATH")
      ->capture_default_str();
  app.add_option("-n,--count", max_objects, "watch: exit after N STRIDE/ATT objects (0 = no limit)")
      ->type_name("N");
  app.add_option("-x,--seconds", seconds,
                 "watch: exit after SECONDS; other commands: wait this long for the reply "
                 "(default 10)")
      ->type_name("SECONDS")
      ->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "Print gaitd's JSON lines as they are, not text");
  app.add_flag("--utc", utc, "Times in UTC rather than local time");

  client::WatchReq watch_req;
  watch_req.enable = true;
  std::string watch_device;
  bool watch_attitude = false;
  bool watch_no_strides = false;
  bool watch_early = false;
  double watch_rate = 0;
  CLI::App* watch = app.add_subcommand("watch", "Stream strides (and attitude) as they come");
  watch->add_option("--device", watch_device, "Only this sensor (default: all)")->type_name("NAME");
  watch->add_flag("--attitude", watch_attitude, "Also stream ATT objects (the foot's attitude)");
  watch->add_option("--rate", watch_rate, "ATT rate, Hz (default 10, capped at the sensor rate)")
      ->type_name("HZ")
      ->check(CLI::PositiveNumber);
  watch->add_flag("--no-strides", watch_no_strides, "No STRIDE objects (with --attitude)");
  watch->add_flag("--early", watch_early,
                  "Also stream EARLY objects: each stride's early estimate, about 90 ms after "
                  "the foot lands, before its STRIDE (for biofeedback; less accurate)");

  CLI::App* status = app.add_subcommand("status", "Daemon health and per-sensor counters");
  CLI::App* devices = app.add_subcommand("devices", "The configured sensors");
  client::StridesReq strides_req;
  std::string strides_device;
  CLI::App* strides = app.add_subcommand("strides", "Stored strides");
  strides->add_option("--since", strides_req.since, "First stride index (inclusive)")
      ->type_name("N")
      ->capture_default_str();
  strides->add_option("--limit", strides_req.limit, "At most M strides (1..1000)")
      ->type_name("M")
      ->check(CLI::Range(std::uint64_t{1}, client::kMaxStridesLimit))
      ->capture_default_str();
  strides->add_option("--device", strides_device, "Only this sensor (default: all)")
      ->type_name("NAME");
  CLI::App* poll = app.add_subcommand("poll", "The latest stride and attitude per sensor");
  CLI::App* version = app.add_subcommand("version", "gaitd's release and protocol version");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }

  const gaitd::ctl::FormatOptions opt{utc, false};
  if (watch->parsed()) {
    if (watch_no_strides && !watch_attitude) {
      std::fprintf(stderr, "gaitctl: watch --no-strides needs --attitude (nothing to watch)\n");
      return 2;
    }
    if (!watch_device.empty())
      watch_req.device = watch_device;
    if (watch_attitude)
      watch_req.attitude = true;
    if (watch_no_strides)
      watch_req.strides = false;
    watch_req.early = watch_early;  // gaitd's default is on; a table reads better without
    if (watch_rate > 0)
      watch_req.rate_hz = watch_rate;
    gaitd::ctl::WatchPrinter printer(max_objects, json, opt);
    return run(socket_path, watch_req, printer, seconds, true);
  }

  client::Request request;
  std::string reply_class;
  if (status->parsed()) {
    request = client::StatusReq{};
    reply_class = "STATUS";
  } else if (devices->parsed()) {
    request = client::DevicesReq{};
    reply_class = "DEVICES";
  } else if (strides->parsed()) {
    if (!strides_device.empty())
      strides_req.device = strides_device;
    request = strides_req;
    reply_class = "STRIDES";
  } else if (poll->parsed()) {
    request = client::PollReq{};
    reply_class = "POLL";
  } else if (version->parsed()) {
    request = client::VersionReq{};
    reply_class = "VERSION";
  } else {
    std::fprintf(stderr, "gaitctl: no command given (see gaitctl --help)\n");
    return 2;
  }
  gaitd::ctl::ReplyPrinter printer(reply_class, json, opt);
  return run(socket_path, request, printer, seconds, false);
}
