// One stride as one line of JSON: the output format of gaitd-offline --strides
// (documented in docs/offline-csv.md, "Output"). The fields after "index" are those of the
// daemon's STRIDE object (proto::client::write_stride_fields, proto/client-protocol.md).
#pragma once

#include <string>

#include "gaitd/estimator/types.hpp"

namespace gaitd::offline {

// The JSON object of a stride, on one line, without the newline. Angles in degrees, lengths
// in metres, times in seconds; "reason" is present only for an invalid stride, "notes" only
// when there is one, and each gait event (and each time formed from one) only when found.
std::string stride_json(const est::StrideResult& s);

// The early estimate of a stride likewise (gaitd-offline --early): "index", then the fields
// of the daemon's EARLY object (proto::client::write_early_fields).
std::string early_json(const est::EarlyStride& e);

}  // namespace gaitd::offline
