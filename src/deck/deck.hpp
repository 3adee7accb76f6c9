#pragma once
// The deck reader: turns a TOML input deck into a validated dem::SimulationSpec, or into the complete list
// of what is wrong with it. Every check on user input lives here, so the engine can trust its spec.
// The deck layout, key by key, is documented in docs/deck_reference.md.
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "core/spec.hpp"

namespace dem {

struct DeckError {
  std::string file;    // the deck's path as given
  std::string key;     // full key path, e.g. "material[1].friction"; empty for file-level problems
  std::string reason;  // what is wrong, in words
  int line = 0;        // 1-based line in the deck where the problem sits; 0 when unknown
  int column = 0;      // 1-based column, given for TOML syntax errors only; 0 when unknown
};

// Exactly one of the two is meaningful: spec is set if and only if errors is empty.
struct DeckResult {
  std::optional<SimulationSpec> spec;
  std::vector<DeckError> errors;
};

// Reads and validates the deck at `path`. Never throws: a missing, unreadable, empty or malformed file is
// reported as an error like any other.
DeckResult read_deck(const std::string& path);

// Same, for deck text already in memory; `path_for_messages` is used in the errors and stored as deck_path.
DeckResult read_deck_text(const std::string& text, const std::string& path_for_messages);

// Writes the resolved spec as a TOML deck in the layout read_deck accepts, every default filled in, so that
// reading the output back gives the same spec (and the same output).
void print_resolved_deck(const SimulationSpec& spec, std::ostream& out);

// One line: "FILE: KEY: REASON" (or "FILE: REASON" without a key), followed by " (line N)" or
// " (line N, column C)" when the position is known.
std::string format_error(const DeckError& error);

}  // namespace dem
