// CAN sample sources: the sensors of one bus, each decoded by gaitd's native protocol (by
// node id) or by a DBC mapping (proto/can/mappings.md), from a SocketCAN interface or from a
// candump log replayed. Channel i of the SampleHandler is sensors[i].
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gaitd/drivers/sample_source.hpp"
#include "gaitd/drivers/socketcan.hpp"

namespace gaitd::drivers {

struct CanSensorSpec {
  std::string name;               // e.g. "left_foot"
  int node = -1;                  // native protocol: node id 0..15
  std::filesystem::path mapping;  // or a DBC mapping file (then node is not used)
};

// Every data frame received, before decoding (for a raw candump recording of the bus).
using CanFrameHandler = std::function<void(const proto::CanFrame&)>;

// Throws proto::ConfigError for a mapping that cannot be used, std::invalid_argument for
// node ids out of range or given twice.
std::unique_ptr<SampleSource> make_socketcan_source(boost::asio::io_context& io,
                                                    const SocketCanSettings& can,
                                                    const std::vector<CanSensorSpec>& sensors,
                                                    SampleSource::SampleHandler on_sample,
                                                    SampleSource::StateHandler on_state = {},
                                                    CanFrameHandler on_frame = {});

std::unique_ptr<SampleSource> make_candump_replay_source(boost::asio::io_context& io,
                                                         const std::string& path,
                                                         const ReplaySettings& replay,
                                                         const std::vector<CanSensorSpec>& sensors,
                                                         SampleSource::SampleHandler on_sample,
                                                         SampleSource::DoneHandler on_done = {});

}  // namespace gaitd::drivers
