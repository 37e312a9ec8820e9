#pragma once
// Whitespace-separated tokens of a text mesh file with line numbers for error messages; shared
// by the OFF, ASCII PLY and ASCII STL readers.
#include <charconv>
#include <cstdlib>
#include <string>
#include <string_view>

#include "lapmesh/error.h"

namespace lapmesh::io {

class TextTokens {
 public:
  // format names the file type in messages; comment starts a comment running to the line's end
  // ('\0' for none); first_line is the line number where text begins.
  TextTokens(std::string_view text, const char* format, char comment = '\0', size_t first_line = 1)
      : text_(text), format_(format), comment_(comment), line_(first_line) {}

  // The next token, or an empty view at the end of the text.
  std::string_view next() {
    skip_space();
    const size_t begin = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != comment_) ++pos_;
    return text_.substr(begin, pos_ - begin);
  }

  bool at_end() {
    skip_space();
    return pos_ >= text_.size();
  }

  // Drops what is left of the current line (extra columns such as OFF face colours).
  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  }

  double number(const std::string& what) {
    const std::string_view token = next();
    double value = 0.0;
    auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (token.empty() || end != token.data() + token.size() ||
        (ec != std::errc() && ec != std::errc::result_out_of_range))
      fail("expected a number for " + what + ", found " + quoted(token));
    // Out of double's range (1e999 or 1e-999): strtod gives infinity, which validation reports
    // as non-finite, or the underflowed tiny value.
    if (ec == std::errc::result_out_of_range)
      return std::strtod(std::string(token).c_str(), nullptr);
    return value;
  }

  long long integer(const std::string& what) {
    const std::string_view token = next();
    long long value = 0;
    auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (token.empty() || ec != std::errc() || end != token.data() + token.size())
      fail("expected an integer for " + what + ", found " + quoted(token));
    return value;
  }

  // Consumes the next token, which must be `word`.
  void expect(std::string_view word) {
    const std::string_view token = next();
    if (token != word) fail("expected '" + std::string(word) + "', found " + quoted(token));
  }

  size_t line() const { return line_; }
  size_t remaining_bytes() const { return text_.size() - pos_; }

  [[noreturn]] void fail(const std::string& message) const {
    throw InputError(std::string(format_) + " line " + std::to_string(line_) + ": " + message);
  }

 private:
  static bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
  }

  static std::string quoted(std::string_view token) {
    if (token.empty()) return "the end of the file";
    std::string out(1, '\'');
    out.append(token.substr(0, 40));
    out += '\'';
    return out;
  }

  void skip_space() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
        ++pos_;
      } else if (is_space(c)) {
        ++pos_;
      } else if (comment_ != '\0' && c == comment_) {
        skip_line();
      } else {
        break;
      }
    }
  }

  std::string_view text_;
  const char* format_;
  char comment_;
  size_t pos_ = 0;
  size_t line_;
};

}  // namespace lapmesh::io
