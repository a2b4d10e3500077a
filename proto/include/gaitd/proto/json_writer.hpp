// A JSON text writer for the objects gaitd sends per stride and per sample (STRIDE, EARLY,
// ATT, and gaitd-offline's lines): it appends the text to a string as the fields come,
// without building a tree. nlohmann::ordered_json built and dumped each of these in about
// 5 µs; most of it went to the tree's allocations (docs/performance.md).
//
// The text is what nlohmann's dump() gives for the same values: numbers rounded to a number
// of decimals as rounded() does, laid out as nlohmann lays them out ("1.0" for a whole number,
// "0.0001", "5e-05" below 1e-4), non-finite numbers as null, strings escaped alike (invalid
// UTF-8 replaced by U+FFFD). One difference: a number is always the shortest text that reads
// back as the rounded double, the decimal it was rounded to, where nlohmann's Grisu2 now and
// then gives more digits (78497.80530000001 for 78497.8053; 0.05 % of random values).
// tests/proto/test_json_writer.cpp holds it to that.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace gaitd::proto {

class JsonWriter {
 public:
  // Appends to out (which it does not clear).
  explicit JsonWriter(std::string& out) : out_(out) {}

  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  // An object's key. k is written as it is: plain ASCII that needs no escape (the field
  // names of proto/client-protocol.md).
  JsonWriter& key(std::string_view k);
  // x rounded to `decimals` places (0..15) as rounded() does; null when not finite.
  JsonWriter& number(double x, int decimals);
  JsonWriter& integer(std::uint64_t x);
  JsonWriter& integer(std::int64_t x);
  JsonWriter& boolean(bool b);
  JsonWriter& string(std::string_view s);

 private:
  JsonWriter& open(char bracket);   // a container begins: no ',' before its first value
  JsonWriter& close(char bracket);  // it ends: the next value needs a ','
  template <class I>
  JsonWriter& write_integer(I x);
  void separate() {
    if (comma_)
      out_ += ',';
  }
  std::string& out_;
  bool comma_ = false;  // the next value or key needs a ',' before it
};

// Appends x rounded to `decimals` places (0..15) as JSON: the shortest text of
// rounded(x, decimals), in nlohmann's layout.
void append_json_number(std::string& out, double x, int decimals);

// 10^d for d in 0..15, exactly.
double pow10_exact(int d);

}  // namespace gaitd::proto
