#include "deck/section.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace dem::deck_detail {

void Diagnostics::add(std::string key, std::string reason, int line, int column, std::string file) {
  errors_.push_back(DeckError{file.empty() ? file_ : std::move(file), std::move(key), std::move(reason), line, column});
}

bool Range::contains(double v) const {
  const bool above = lo_closed ? v >= lo : v > lo;
  const bool below = hi_closed ? v <= hi : v < hi;
  return above && below;
}

std::string Range::describe() const {
  const bool no_lo = std::isinf(lo), no_hi = std::isinf(hi);
  if (no_lo && no_hi) return "finite";
  if (no_hi) return fmt::format("{} {}", lo_closed ? ">=" : ">", lo);
  if (no_lo) return fmt::format("{} {}", hi_closed ? "<=" : "<", hi);
  return fmt::format("in {}{}, {}{}", lo_closed ? '[' : '(', lo, hi, hi_closed ? ']' : ')');
}

std::string toml_number(double v) {
  // to_chars without a precision gives the shortest digits that read back to the same double. Large and
  // tiny magnitudes read better as 1e+09 than as 1000000000.0; TOML accepts both.
  const double a = std::abs(v);
  const auto format = (a >= 1e6 || (a < 1e-4 && a > 0.0)) ? std::chars_format::scientific : std::chars_format::fixed;
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, format);
  std::string s(buf, ec == std::errc() ? end : buf);
  // A '.' or an exponent makes it a TOML float rather than an integer.
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string_view type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "table";
    case toml::node_type::array: return "array";
    case toml::node_type::string: return "string";
    case toml::node_type::integer: return "integer";
    case toml::node_type::floating_point: return "float";
    case toml::node_type::boolean: return "boolean";
    case toml::node_type::date: return "date";
    case toml::node_type::time: return "time";
    case toml::node_type::date_time: return "date-time";
    default: return "nothing";
  }
}

bool to_vec3(const toml::node& n, Vec3& out, std::string& why) {
  const toml::array* a = n.as_array();
  if (a == nullptr || a->size() != 3) {
    why = a == nullptr ? fmt::format("must be an array of 3 numbers (got {})", type_name(n))
                       : fmt::format("must be an array of 3 numbers (got {} elements)", a->size());
    return false;
  }
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    const toml::node& e = (*a)[static_cast<std::size_t>(i)];
    const std::optional<double> d = e.is_number() ? e.value<double>() : std::nullopt;
    if (!d) {
      why = fmt::format("must be an array of 3 numbers (element {} is a {})", i, type_name(e));
      return false;
    }
    if (!std::isfinite(*d)) {
      why = fmt::format("must be an array of 3 finite numbers (element {} is {})", i, *d);
      return false;
    }
    v[i] = *d;
  }
  out = v;
  return true;
}

// Levenshtein distance, for the "did you mean" hint of an unknown key.
static std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

Section::Section(const toml::table& table, std::string path, Diagnostics& diag)
    : table_(&table), path_(std::move(path)), diag_(&diag), present_(true),
      line_(static_cast<int>(table.source().begin.line)) {}

std::string Section::path_of(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

int Section::line_of(std::string_view key) const {
  const toml::node* n = table_->get(key);
  const int line = n != nullptr ? static_cast<int>(n->source().begin.line) : 0;
  return line > 0 ? line : line_;
}

void Section::error(std::string_view key, std::string reason) {
  // A key read from an included fragment is reported against that file (toml++ records each node's source).
  const toml::node* n = table_->get(key);
  const toml::source_region& src = n != nullptr ? n->source() : table_->source();
  std::string file = src.path ? std::string(*src.path) : std::string();
  diag_->add(path_of(key), std::move(reason), line_of(key), 0, std::move(file));
}

void Section::missing(std::string_view key) {
  declare(key);
  // A missing key has no line of its own; the table's header line tells the user which entry lacks it.
  const toml::source_region& src = table_->source();
  diag_->add(path_of(key), "required value is missing", line_, 0, src.path ? std::string(*src.path) : std::string());
}

const toml::node* Section::node(std::string_view key) {
  declare(key);
  return table_->get(key);
}

bool Section::check_type(std::string_view key, const toml::node& n, bool ok, std::string_view wanted) {
  if (!ok) error(key, fmt::format("must be {} (got {})", wanted, type_name(n)));
  return ok;
}

bool Section::number(std::string_view key, double& out, const Range& range, Need need) {
  const toml::node* n = node(key);
  if (n == nullptr) {
    if (need == Need::Required) missing(key);
    return false;
  }
  if (!check_type(key, *n, n->is_number(), "a number")) return false;
  const double v = n->value<double>().value_or(0.0);
  if (!std::isfinite(v)) {
    error(key, fmt::format("must be a finite number (got {})", v));
    return false;
  }
  if (!range.contains(v)) {
    error(key, fmt::format("must be {} (got {})", range.describe(), v));
    return false;
  }
  out = v;
  return true;
}

bool Section::integer(std::string_view key, std::int64_t& out, std::int64_t min, Need need) {
  const toml::node* n = node(key);
  if (n == nullptr) {
    if (need == Need::Required) missing(key);
    return false;
  }
  if (!check_type(key, *n, n->is_integer(), "an integer")) return false;
  const std::int64_t v = n->value<std::int64_t>().value_or(0);
  if (v < min) {
    error(key, fmt::format("must be >= {} (got {})", min, v));
    return false;
  }
  out = v;
  return true;
}

bool Section::boolean(std::string_view key, bool& out) {
  const toml::node* n = node(key);
  if (n == nullptr) return false;
  if (!check_type(key, *n, n->is_boolean(), "true or false")) return false;
  out = n->value<bool>().value_or(false);
  return true;
}

bool Section::string_value(std::string_view key, std::string& out) {
  const toml::node* n = node(key);
  if (n == nullptr) return false;
  if (!check_type(key, *n, n->is_string(), "a string")) return false;
  out = n->value<std::string>().value_or("");
  return true;
}

bool Section::string(std::string_view key, std::string& out, Need need) {
  if (!has(key) && need == Need::Required) {
    missing(key);
    return false;
  }
  return string_value(key, out);
}

bool Section::strings(std::string_view key, std::vector<std::string>& out) {
  const toml::node* n = node(key);
  if (n == nullptr) return false;
  const toml::array* a = n->as_array();
  if (!check_type(key, *n, a != nullptr && (a->empty() || a->is_homogeneous(toml::node_type::string)), "an array of strings"))
    return false;
  out.clear();
  for (const toml::node& e : *a) out.push_back(e.value<std::string>().value_or(""));
  return true;
}

bool Section::vec3(std::string_view key, Vec3& out, Need need) {
  const toml::node* n = node(key);
  if (n == nullptr) {
    if (need == Need::Required) missing(key);
    return false;
  }
  std::string why;
  if (!to_vec3(*n, out, why)) {
    error(key, why);
    return false;
  }
  return true;
}

bool Section::direction(std::string_view key, Vec3& out) {
  Vec3 v;
  if (!vec3(key, v)) return false;
  if (norm2(v) == 0.0) {
    error(key, "must be a nonzero vector");
    return false;
  }
  out = normalized(v);
  return true;
}

Section Section::child(std::string_view key) {
  // Absent tables read as empty ones, so defaults and "required" checks follow the same path either way.
  static const toml::table empty;
  const toml::node* n = node(key);
  if (n != nullptr && !n->is_table()) error(key, fmt::format("must be a table (got {})", type_name(*n)));
  const toml::table* t = n != nullptr ? n->as_table() : nullptr;
  Section s(t != nullptr ? *t : empty, path_of(key), *diag_);
  s.present_ = t != nullptr;
  if (t == nullptr) s.line_ = line_;
  return s;
}

std::vector<Section> Section::children(std::string_view key) {
  std::vector<Section> out;
  const toml::node* n = node(key);
  if (n == nullptr) return out;
  const toml::array* a = n->as_array();
  if (a == nullptr) {
    error(key, fmt::format("must be an array of tables, written [[{}]] (got {})", key, type_name(*n)));
    return out;
  }
  for (std::size_t i = 0; i < a->size(); ++i) {
    const std::string name = fmt::format("{}[{}]", path_of(key), i);
    const toml::node& e = (*a)[i];
    if (const toml::table* t = e.as_table()) {
      out.emplace_back(*t, name, *diag_);
    } else {
      diag_->add(name, fmt::format("must be a table (got {})", type_name(e)),
                 static_cast<int>(e.source().begin.line));
    }
  }
  return out;
}

void Section::finish() {
  for (const auto& [k, v] : *table_) {
    const std::string_view name = k.str();
    if (known_.count(name) != 0) continue;
    std::string reason = "unknown key";
    std::size_t best = 3;  // suggest only close spellings: a real typo, not an unrelated word
    for (const std::string& candidate : known_) {
      const std::size_t d = edit_distance(name, candidate);
      if (d < best && d <= std::max<std::size_t>(1, candidate.size() / 3)) {
        best = d;
        reason = fmt::format("unknown key; did you mean '{}'?", candidate);
      }
    }
    const int line = static_cast<int>(k.source().begin.line);
    const toml::source_region& src = line > 0 ? k.source() : table_->source();
    diag_->add(path_of(name), reason, line > 0 ? line : line_, 0, src.path ? std::string(*src.path) : std::string());
  }
}

}  // namespace dem::deck_detail
