// proto::LineReader: std::getline's lines, whatever pieces the input comes in.
#include <gtest/gtest.h>

#include <istream>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/line_reader.hpp"
#include "pieces_buf.hpp"

namespace gaitd::proto {
namespace {

std::vector<std::string> getline_lines(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);)
    out.push_back(line);
  return out;
}

std::vector<std::string> reader_lines(std::istream& in) {
  LineReader r(in, "t.txt");
  std::vector<std::string> out;
  std::string_view line;
  while (r.next(line)) {
    out.emplace_back(line);
    EXPECT_EQ(r.line_number(), out.size());
  }
  EXPECT_FALSE(r.next(line));  // and stays at the end
  return out;
}

std::vector<std::string> reader_lines(const std::string& text, std::vector<std::size_t> pieces) {
  test::PiecesBuf buf(text, std::move(pieces));
  std::istream in(&buf);
  return reader_lines(in);
}

// Lines of every length from empty to several blocks (the reader's block is 64 KiB), some
// ending in '\r', some without a final newline.
std::string random_text(std::mt19937& rng, bool final_newline) {
  std::string text;
  std::uniform_int_distribution<int> len(0, 120), ch(32, 126), kind(0, 40);
  for (int i = 0; i < 3000; ++i) {
    const int k = kind(rng);
    const int n = k == 0 ? 70000 : k == 1 ? 0 : len(rng);
    for (int j = 0; j < n; ++j)
      text += static_cast<char>(ch(rng));
    if (k == 2)
      text += '\r';
    text += '\n';
  }
  if (!final_newline)
    text += "last line without a newline";
  return text;
}

TEST(LineReader, GivesGetlinesLinesWhateverPiecesTheInputComesIn) {
  std::mt19937 rng(7);
  for (const bool final_newline : {true, false}) {
    const std::string text = random_text(rng, final_newline);
    const std::vector<std::string> want = getline_lines(text);
    ASSERT_GT(want.size(), 3000u - 1);
    EXPECT_EQ(reader_lines(text, {1}), want);
    EXPECT_EQ(reader_lines(text, {4095}), want);
    EXPECT_EQ(reader_lines(text, {65536}), want);
    EXPECT_EQ(reader_lines(text, {3, 70001, 1, 65535, 2, 131072, 17}), want);
    std::istringstream in(text);
    EXPECT_EQ(reader_lines(in), want);
  }
}

TEST(LineReader, EmptyInputsAndLoneNewlines) {
  EXPECT_TRUE(reader_lines("", {5}).empty());
  EXPECT_EQ(reader_lines("\n", {1}), std::vector<std::string>{""});
  EXPECT_EQ(reader_lines("\n\nx", {1}), (std::vector<std::string>{"", "", "x"}));
  EXPECT_EQ(reader_lines("a\r\n", {1}), std::vector<std::string>{"a\r"});
}

TEST(LineReader, AReadErrorIsAnInputErrorAtTheLineItStopsIn) {
  const std::string text = "one\ntwo\nthree\n";
  test::PiecesBuf buf(text, {2}, 6);  // fails inside "two"
  std::istream in(&buf);
  LineReader r(in, "t.txt");
  std::string_view line;
  ASSERT_TRUE(r.next(line));
  EXPECT_EQ(line, "one");
  try {
    r.next(line);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "t.txt");
    EXPECT_EQ(e.line(), 2u);
    EXPECT_EQ(e.detail(), "read error");
  }
}

}  // namespace
}  // namespace gaitd::proto
