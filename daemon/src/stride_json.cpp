#include "stride_json.hpp"

#include "gaitd/proto/client_protocol.hpp"
#include "gaitd/proto/json_writer.hpp"

namespace gaitd::offline {

std::string stride_json(const est::StrideResult& s) {
  std::string out;
  out.reserve(896);
  proto::JsonWriter w(out);
  w.begin_object().key("index").integer(s.index);
  proto::client::write_stride_fields(w, s);  // the same fields as the daemon's STRIDE object
  w.end_object();
  return out;
}

std::string early_json(const est::EarlyStride& e) {
  std::string out;
  out.reserve(640);
  proto::JsonWriter w(out);
  w.begin_object().key("index").integer(e.index);
  proto::client::write_early_fields(w, e);
  w.end_object();
  return out;
}

}  // namespace gaitd::offline
