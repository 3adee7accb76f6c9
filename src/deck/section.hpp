#pragma once
// Internal to the deck reader: typed, checked access to one TOML table, which remembers every key the
// reader asked for so that whatever is left over (a typo, a key from another table) can be reported.
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "core/vec3.hpp"
#include "deck/deck.hpp"

namespace dem::deck_detail {

// Collects the errors of one deck; the reader never stops at the first one.
class Diagnostics {
 public:
  explicit Diagnostics(std::string file) : file_(std::move(file)) {}
  // `file` names the deck fragment the key came from when it is not the deck itself (an `include`).
  void add(std::string key, std::string reason, int line = 0, int column = 0, std::string file = "");
  bool empty() const { return errors_.empty(); }
  std::size_t count() const { return errors_.size(); }
  std::vector<DeckError> take() { return std::move(errors_); }

 private:
  std::string file_;
  std::vector<DeckError> errors_;
};

// An interval of allowed values, with the words that describe it in messages.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_closed = true, hi_closed = true;

  bool contains(double v) const;
  std::string describe() const;  // e.g. "> 0", ">= 0", "in [0, 1)"
};
inline constexpr Range kAnyValue{};
inline constexpr Range kPositive{0.0, std::numeric_limits<double>::infinity(), false, true};
inline constexpr Range kNonNegative{0.0, std::numeric_limits<double>::infinity(), true, true};

enum class Need { Optional, Required };

// Renders a number so that TOML reads back the same double: shortest round-trip digits, always a float.
std::string toml_number(double v);

class Section {
 public:
  // `path` is the table's full key path ("" for the root, "material[1]", "wall[0].motion").
  Section(const toml::table& table, std::string path, Diagnostics& diag);

  const std::string& path() const { return path_; }
  std::string path_of(std::string_view key) const;
  bool present() const { return present_; }  // false for a table the deck leaves out
  int line() const { return line_; }
  bool has(std::string_view key) const { return table_->contains(key); }

  // The typed readers. Each declares `key` as known, leaves `out` untouched when the key is absent (so `out`
  // holds the default), and reports a missing required value, a wrong type or a value out of `range`.
  // They return true only when a valid value was stored.
  bool number(std::string_view key, double& out, const Range& range = kAnyValue, Need need = Need::Optional);
  bool integer(std::string_view key, std::int64_t& out, std::int64_t min, Need need = Need::Optional);
  bool boolean(std::string_view key, bool& out);
  bool string(std::string_view key, std::string& out, Need need = Need::Optional);
  bool vec3(std::string_view key, Vec3& out, Need need = Need::Optional);
  // An array of strings (possibly empty).
  bool strings(std::string_view key, std::vector<std::string>& out);
  // A direction: any nonzero vector, stored normalised.
  bool direction(std::string_view key, Vec3& out);
  // A string that must be one of `options`, stored as the matching value.
  template <class E>
  bool choice(std::string_view key, E& out, std::initializer_list<std::pair<std::string_view, E>> options);

  // The raw node (declared known), or nullptr when absent.
  const toml::node* node(std::string_view key);
  // A sub-table; a Section over an empty table (present() == false) when absent or of the wrong type.
  Section child(std::string_view key);
  // The entries of an array of tables ([[key]]), named "key[i]"; entries that are not tables are reported.
  std::vector<Section> children(std::string_view key);

  // Reports a problem with `key` of this table, at the key's line when it is present.
  void error(std::string_view key, std::string reason);
  void missing(std::string_view key);
  // Reports every key that no reader asked for. Call once, after all the reads.
  void finish();

 private:
  void declare(std::string_view key) { known_.emplace(key); }
  int line_of(std::string_view key) const;
  bool check_type(std::string_view key, const toml::node& n, bool ok, std::string_view wanted);
  bool string_value(std::string_view key, std::string& out);

  const toml::table* table_;
  std::string path_;
  Diagnostics* diag_;
  bool present_;
  int line_;
  std::set<std::string, std::less<>> known_;
};

// "string", "integer", ... for messages.
std::string_view type_name(const toml::node& n);
// A TOML array of exactly three numbers, or an explanation of why not.
bool to_vec3(const toml::node& n, Vec3& out, std::string& why);

template <class E>
bool Section::choice(std::string_view key, E& out, std::initializer_list<std::pair<std::string_view, E>> options) {
  std::string word;
  if (!string_value(key, word)) return false;
  for (const auto& [name, value] : options) {
    if (name == word) {
      out = value;
      return true;
    }
  }
  std::string allowed;
  for (const auto& option : options) allowed += (allowed.empty() ? "\"" : ", \"") + std::string(option.first) + "\"";
  error(key, "must be one of " + allowed + " (got \"" + word + "\")");
  return false;
}

}  // namespace dem::deck_detail
