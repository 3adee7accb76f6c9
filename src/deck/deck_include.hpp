#pragma once
// Deck fragments: a deck (or a fragment) may say `include = ["soil.toml", ...]`, paths relative to its own
// file. The fragments are merged into the including deck before anything is validated:
//   - tables merge key by key, recursively;
//   - arrays of tables ([[stage]], [[wall]], [[material]], ...) concatenate, the included entries first, in the
//     order of `include`;
//   - any other key set in two files is an error naming both (a fragment is never silently overridden: the
//     calibrated material a deck includes is the material it runs with).
// Each merged node keeps its own file and line, so errors point into the fragment that holds the key.
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "deck/section.hpp"

namespace dem::deck_detail {

struct DeckSource {
  std::string path;  // as resolved (the including file's directory + the include string)
  std::string text;
  int depth = 1;  // 1: included by the deck, 2: by a fragment it includes, ...
  bool declares_bed = false;  // the fragment itself has a [bed] table
};

// Resolves `table`'s includes (recursively) in place. `path` is the file `table` was parsed from; the
// included files' texts are appended to `sources` in the order they are merged. Returns false (with errors
// in `diag`) when an include is missing, malformed, circular or conflicts with what includes it.
bool resolve_includes(toml::table& table, const std::string& path, Diagnostics& diag, std::vector<DeckSource>& sources,
                      std::vector<std::string> chain = {});

}  // namespace dem::deck_detail
