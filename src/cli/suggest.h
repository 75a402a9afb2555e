// A suggestion for a mistyped subcommand or option name ("did you mean
// --field?"), from the names the program registered.
#ifndef MAGCAL_CLI_SUGGEST_H_
#define MAGCAL_CLI_SUGGEST_H_

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace magcal::cli {

// The edit distance (insertions, deletions, substitutions, transpositions
// of neighbours) between a and b.
int EditDistance(const std::string& a, const std::string& b);

// The closest of `names` to `typed` within the distance a typo makes (2, or
// 1 for names of up to 4 characters); "" where none is that close.
std::string ClosestName(const std::string& typed,
                        const std::vector<std::string>& names);

// For a command line the parser refused: "did you mean ...?" lines for its
// first argument where it names no subcommand, and for each --option that
// the subcommand does not have; "" where nothing is close.
std::string Suggestions(CLI::App& app, const std::vector<std::string>& args);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_SUGGEST_H_
