// Suggestions for mistyped names (cli/suggest.h).
#include "cli/suggest.h"

#include <algorithm>

namespace magcal::cli {

int EditDistance(const std::string& a, const std::string& b) {
  // Optimal string alignment: Levenshtein with adjacent transpositions.
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1, 0));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] =
          std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

std::string ClosestName(const std::string& typed,
                        const std::vector<std::string>& names) {
  const int limit = typed.size() <= 4 ? 1 : 2;
  std::string best;
  int best_distance = limit + 1;
  for (const std::string& name : names) {
    const int d = EditDistance(typed, name);
    if (d < best_distance && d > 0) {
      best = name;
      best_distance = d;
    }
  }
  return best;
}

std::string Suggestions(CLI::App& app, const std::vector<std::string>& args) {
  std::vector<std::string> commands;
  CLI::App* command = nullptr;
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    commands.push_back(sub->get_name());
    if (!args.empty() && sub->get_name() == args[0]) command = sub;
  }
  std::string out;
  if (args.empty()) return out;
  if (command == nullptr) {
    if (args[0].rfind("-", 0) == 0) return out;
    const std::string near = ClosestName(args[0], commands);
    if (!near.empty()) out += "magcal: did you mean '" + near + "'?\n";
    return out;
  }
  std::vector<std::string> options;
  for (const CLI::Option* o : command->get_options()) {
    for (const std::string& n : o->get_lnames()) options.push_back("--" + n);
  }
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) != 0 || a.size() < 3) continue;
    const std::string name = a.substr(0, a.find('='));
    if (std::find(options.begin(), options.end(), name) != options.end()) {
      continue;
    }
    const std::string near = ClosestName(name, options);
    if (!near.empty()) {
      out += "magcal: " + name + ": did you mean " + near + "?\n";
    }
  }
  return out;
}

}  // namespace magcal::cli
