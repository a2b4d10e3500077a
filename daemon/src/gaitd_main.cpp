// gaitd: the gait-lab daemon. See README.md, docs/configuration.md and
// proto/client-protocol.md.
#include <systemd/sd-daemon.h>

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <csignal>
#include <cstdlib>
#include <iostream>

#include "config.hpp"
#include "daemon.hpp"

namespace {

// EX_CONFIG (sysexits.h): the unit's RestartPreventExitStatus= keeps systemd from
// restarting a daemon whose configuration cannot work.
constexpr int kExitConfig = 78;

// Under systemd (journald adds the time and the unit), plain "level: message" lines on
// stderr; by hand, with the local time in front.
void setup_logging(const std::string& level) {
  auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  auto logger = std::make_shared<spdlog::logger>("gaitd", sink);
  const bool journal =
      std::getenv("JOURNAL_STREAM") != nullptr || std::getenv("INVOCATION_ID") != nullptr;
  logger->set_pattern(journal ? "%l: %v" : "%Y-%m-%d %H:%M:%S.%e gaitd %l: %v");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::flush_on(spdlog::level::trace);  // a line a second at most: no buffering needed
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "gaitd: stride length and foot orientation from foot-mounted IMUs (CAN, UART, replay, "
      "simulation), served to clients on a Unix socket.\n"
      "Configuration: docs/configuration.md; client protocol: proto/client-protocol.md.",
      "gaitd"};
  std::string config_path = gaitd::daemon::kDefaultConfigPath;
  std::string log_level;
  bool check = false;
  app.add_option("-c,--config", config_path, "Configuration file (TOML)")->capture_default_str();
  app.add_option("--log-level", log_level,
                 "Override the configuration's log level (trace, debug, info, warn, error)");
  app.add_flag("--check", check, "Read and check the configuration, then exit");
  app.set_version_flag("--version", std::string("gaitd ") + gaitd::daemon::kRelease);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  setup_logging(log_level.empty() ? "info" : log_level);
  gaitd::daemon::Config config;
  try {
    config = gaitd::daemon::load_config(config_path);
  } catch (const gaitd::proto::FileError& e) {
    spdlog::critical("{}", e.what());
    return kExitConfig;
  }
  if (log_level.empty())
    spdlog::set_level(spdlog::level::from_str(config.log_level));
  if (check) {
    std::cout << config_path << ": ok, " << config.sensors.size() << " sensor"
              << (config.sensors.size() == 1 ? "" : "s") << "\n";
    return 0;
  }

  // A client that goes away must not kill the daemon (the server sends with MSG_NOSIGNAL;
  // this covers every other descriptor).
  std::signal(SIGPIPE, SIG_IGN);
  // Socket activation: one listening socket from gaitd.socket, else gaitd makes its own.
  gaitd::daemon::DaemonOptions opts;
  opts.config_path = config_path;
  const int n = sd_listen_fds(1);
  if (n == 1) {
    opts.listen_fd = SD_LISTEN_FDS_START;
  } else if (n > 1) {
    spdlog::critical("socket activation passed {} sockets; gaitd takes one", n);
    return kExitConfig;
  }

  boost::asio::io_context io;
  try {
    gaitd::daemon::Daemon daemon(io, opts, std::move(config));
    daemon.start();
    io.run();
  } catch (const gaitd::proto::FileError& e) {
    spdlog::critical("{}", e.what());
    return kExitConfig;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 1;
  }
  spdlog::info("stopped");
  return 0;
}
