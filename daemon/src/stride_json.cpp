#include "stride_json.hpp"

#include "gaitd/proto/client_protocol.hpp"

namespace gaitd::offline {

std::string stride_json(const est::StrideResult& s) {
  namespace client = proto::client;
  client::Json j;
  j["index"] = s.index;
  client::add_stride_fields(j, s);  // the same fields as the daemon's STRIDE object
  return j.dump(-1, ' ', false, client::Json::error_handler_t::replace);
}

std::string early_json(const est::EarlyStride& e) {
  namespace client = proto::client;
  client::Json j;
  j["index"] = e.index;
  client::add_early_fields(j, e);
  return j.dump(-1, ' ', false, client::Json::error_handler_t::replace);
}

}  // namespace gaitd::offline
