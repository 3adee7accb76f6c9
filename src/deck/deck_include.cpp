// `include` of deck fragments (deck_include.hpp).
#include "deck/deck_include.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <fmt/format.h>

namespace dem::deck_detail {
namespace {

namespace fs = std::filesystem;

std::string where(const toml::node& n) {
  const toml::source_region& s = n.source();
  return fmt::format("{} line {}", s.path ? std::string(*s.path) : std::string("?"), s.begin.line);
}

bool is_array_of_tables(const toml::node& n) {
  const toml::array* a = n.as_array();
  return a != nullptr && !a->empty() && a->is_array_of_tables();
}

// Merges `from` into `into`: arrays of tables append `from`'s entries after `into`'s; any other key must
// not be set in both.
// Nodes are moved, never copied: toml++ keeps a node's file and line only through a move.
void merge(toml::table& into, toml::table& from, const std::string& prefix, Diagnostics& diag) {
  for (auto&& [key, value] : from) {
    const std::string name = prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    toml::node* mine = into.get(key.str());
    if (mine == nullptr) {
      into.insert(key, std::move(value));
      continue;
    }
    if (mine->is_table() && value.is_table() && !mine->as_table()->is_inline() && !value.as_table()->is_inline()) {
      merge(*mine->as_table(), *value.as_table(), name, diag);
    } else if (is_array_of_tables(*mine) && is_array_of_tables(value)) {
      for (toml::node& t : *value.as_array()) mine->as_array()->push_back(std::move(t));
    } else {
      diag.add(name, fmt::format("set twice: at {} and at {}; an included fragment's values cannot be overridden",
                                 where(*mine), where(value)),
               static_cast<int>(value.source().begin.line), 0,
               value.source().path ? std::string(*value.source().path) : std::string());
    }
  }
}

}  // namespace

bool resolve_includes(toml::table& table, const std::string& path, Diagnostics& diag, std::vector<DeckSource>& sources,
                      std::vector<std::string> chain) {
  toml::node* inc = table.get("include");
  if (inc == nullptr) return true;
  const int line = static_cast<int>(inc->source().begin.line);
  const std::string self = path;
  std::vector<std::string> names;
  if (const auto* s = inc->as_string()) {
    names.push_back(s->get());
  } else if (const auto* a = inc->as_array(); a != nullptr && a->is_homogeneous(toml::node_type::string)) {
    for (const toml::node& n : *a) names.push_back(n.as_string()->get());
  } else {
    diag.add("include", "must be a file name or an array of file names", line, 0, self);
    return false;
  }
  table.erase("include");
  chain.push_back(fs::weakly_canonical(fs::path(path)).string());
  toml::table merged;
  bool ok = true;
  for (const std::string& name : names) {
    const fs::path file = fs::path(path).parent_path() / name;
    const std::string shown = file.lexically_normal().string();
    const std::string canon = fs::weakly_canonical(file).string();
    if (std::find(chain.begin(), chain.end(), canon) != chain.end()) {
      diag.add("include", fmt::format("\"{}\" includes itself (through {})", name, fmt::join(chain, " -> ")), line, 0, self);
      ok = false;
      continue;
    }
    std::ifstream in(file, std::ios::binary);
    if (!in || fs::is_directory(file)) {
      diag.add("include", fmt::format("cannot read the included file \"{}\" ({})", name, shown), line, 0, self);
      ok = false;
      continue;
    }
    std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    toml::table part;
    try {
      part = toml::parse(text, shown);
    } catch (const toml::parse_error& e) {
      diag.add("", fmt::format("not a valid TOML file: {}", e.description()), static_cast<int>(e.source().begin.line),
               static_cast<int>(e.source().begin.column), shown);
      ok = false;
      continue;
    }
    sources.push_back({shown, text, static_cast<int>(chain.size()), part.contains("bed")});
    if (!resolve_includes(part, shown, diag, sources, chain)) { ok = false; continue; }
    const std::size_t before = diag.count();
    merge(merged, part, "", diag);
    ok = ok && diag.count() == before;
  }
  if (!ok) return false;
  // The including file's own keys last: its arrays of tables follow the fragments' entries.
  const std::size_t before = diag.count();
  merge(merged, table, "", diag);
  table = std::move(merged);
  return diag.count() == before;
}

}  // namespace dem::deck_detail
