// The client request parser (proto/client-protocol.md) on arbitrary lines.
//
// Asserts: parse_request_line never throws (documented: every problem is a RequestError) and
// no exception reaches its catch-all ("internal error parsing the request");
// a line over kMaxRequestBytes gives one error; every parsed request survives
// request_text → parse → request_text unchanged; apply_watch keeps the rate finite and
// positive; every object encoder of an error message gives one line ending in "\n".
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include "fuzz_support.hpp"
#include "gaitd/proto/client_protocol.hpp"

using namespace gaitd::proto::client;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  const std::vector<ParsedCommand> cmds = parse_request_line(line);
  if (size > kMaxRequestBytes)
    FUZZ_CHECK(cmds.size() == 1 && std::holds_alternative<RequestError>(cmds[0]));
  WatchState state;
  for (const ParsedCommand& c : cmds) {
    if (const auto* err = std::get_if<RequestError>(&c)) {
      FUZZ_CHECK(!err->message.empty());
      // parse_request_line turns an escaping exception into this message: a bug.
      FUZZ_CHECK(err->message.rfind("internal error", 0) != 0);
      const std::string out = gaitd::proto::client::line(error(err->message));
      FUZZ_CHECK(!out.empty() && out.back() == '\n');
      FUZZ_CHECK(out.find('\n') == out.size() - 1);
      continue;
    }
    const Request& r = std::get<Request>(c);
    const std::string text = request_text(r);
    const std::vector<ParsedCommand> again = parse_request_line(text);
    FUZZ_CHECK(again.size() == 1);
    FUZZ_CHECK(std::holds_alternative<Request>(again[0]));
    const Request& r2 = std::get<Request>(again[0]);
    FUZZ_CHECK(r2.index() == r.index());
    FUZZ_CHECK(request_text(r2) == text);
    FUZZ_CHECK(command_name(r2) == command_name(r));
    if (const auto* w = std::get_if<WatchReq>(&r)) {
      if (w->rate_hz)
        FUZZ_CHECK(std::isfinite(*w->rate_hz) && *w->rate_hz > 0);
      state = apply_watch(state, *w);
      FUZZ_CHECK(std::isfinite(state.rate_hz) && state.rate_hz > 0);
      FUZZ_CHECK(!state.device || !state.device->empty());
      (void)watch(state).dump();
    }
    if (const auto* s = std::get_if<StridesReq>(&r))
      FUZZ_CHECK(s->limit >= 1 && s->limit <= kMaxStridesLimit);
  }
  return 0;
}
