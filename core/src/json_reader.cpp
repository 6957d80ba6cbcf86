#include "penumbra/core/json_reader.h"

namespace penumbra {

nlohmann::json parseJsonText(const std::string& text, const std::string& file) {
  using json = nlohmann::json;
  json j;
  try {
    j = json::parse(text, nullptr, /*allow_exceptions=*/true, /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    // Convert the byte offset into line:column for the user.
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    if (auto p = what.find("parse error"); p != std::string::npos) what = what.substr(p);
    fileError(file, std::to_string(line) + ":" + std::to_string(col), "malformed JSON: ", what);
  } catch (const json::exception& e) {
    // e.g. out_of_range.406 for a number literal too large for a double (1e999).
    std::string what = e.what();
    if (auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    fileError(file, "", "malformed JSON: ", what);
  }
  return j;
}

}  // namespace penumbra
