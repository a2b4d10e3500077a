// The formats of the recordings gaitd-offline reads (docs/offline-csv.md) and how the format
// of a file is told from its first lines.
//
//   gaitd     time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z[,temp_c][,counter]
//             (drivers::CsvSampleReader)
//   xsens     Xsens MT Manager text export: [// ... | Acquisition frequency: 100 Hz]
//             PacketCounter<TAB>SampleTimeFine<TAB>Acc_X ... Gyr_Z ...
//   xio       x-io: Time (s),Gyroscope X (deg/s),...,Accelerometer X (g),...
//   gaitmap   two header rows: sensor,left_sensor,...  then  axis,acc_x,...
//   columns   any CSV, its columns named by --columns (column_spec.hpp)
// The last four are read by proto::LabExportReader (lab_export_reader.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <optional>
#include <streambuf>
#include <string>
#include <string_view>

namespace gaitd::proto {

enum class RecordingFormat : std::uint8_t { kAuto, kGaitd, kXsens, kXio, kGaitmap, kColumns };

std::string_view format_name(RecordingFormat f);  // "auto", "gaitd", "xsens", ...
std::optional<RecordingFormat> parse_format_name(std::string_view name);

// The format that the first lines of a recording (the text RecordingHead read) are in, by
// the rules of docs/offline-csv.md ("Which format a file is in"); nothing when they are in
// none of them (kColumns is never detected: it needs --columns). Never throws.
std::optional<RecordingFormat> detect_format(std::string_view head);

// The start of an input read for detect_format, and a stream that gives the whole input
// again: the head, then the rest of `in` as it comes (so that stdin and pipes work too; a
// reader of stream() counts lines from the input's first).
// The head is the input up to and including the second line that is not blank, a comment
// ('#' or '//') or an "Acquisition frequency" line, or all of it when it has fewer; never
// more than kMaxHeadBytes (a detection that needs more gives up). Reading it waits for those
// lines. Throws InputError(name, line, "read error") when the stream's read fails.
class RecordingHead {
 public:
  static constexpr std::size_t kMaxHeadBytes = 1 << 20;

  RecordingHead(std::istream& in, const std::string& name);
  RecordingHead(const RecordingHead&) = delete;
  RecordingHead& operator=(const RecordingHead&) = delete;

  const std::string& text() const { return head_; }
  std::istream& stream() { return stream_; }

 private:
  // Gives head_, then forwards to the rest of the input's stream buffer.
  class ChainBuf : public std::streambuf {
   public:
    ChainBuf(std::string& head, std::streambuf* rest);

   protected:
    std::streamsize showmanyc() override;
    int_type underflow() override;
    int_type uflow() override;
    std::streamsize xsgetn(char* s, std::streamsize n) override;

   private:
    std::streambuf* rest_;
  };

  std::string head_;
  ChainBuf buf_;
  std::istream stream_;
};

}  // namespace gaitd::proto
