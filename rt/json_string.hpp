// append_json_string(): a string as a quoted JSON string literal, for the hand-written JSON of
// the live view's documents and the benchmark report.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace sylva::rt {

/// Appends `text` to `out` quoted, with '"', '\\' and control characters escaped (RFC 8259).
inline void append_json_string(std::string& out, std::string_view text) {
  out += '"';
  for (const char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", static_cast<unsigned>(c));
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

}  // namespace sylva::rt
