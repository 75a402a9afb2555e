// The README and docs/*.md name only files that exist: every relative
// markdown link and every backticked path into the repository (src/,
// include/, tests/, ...; a trailing :line or #anchor stripped), outside
// fenced code blocks; every function docs/README.md's equation table names
// stands in a file its row names; and the README stays a page (at most 300
// lines).
#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;

fs::path SourceRoot() {
  return (fs::path(MAGCAL_EXAMPLES_DATA_DIR) / ".." / "..").lexically_normal();
}

// README.md and every docs/*.md, in name order.
std::vector<fs::path> DocumentFiles() {
  const fs::path root = SourceRoot();
  std::vector<fs::path> files = {root / "README.md"};
  std::vector<fs::path> docs;
  for (const auto& e : fs::directory_iterator(root / "docs")) {
    if (e.is_regular_file() && e.path().extension() == ".md") docs.push_back(e.path());
  }
  std::sort(docs.begin(), docs.end());
  files.insert(files.end(), docs.begin(), docs.end());
  return files;
}

// A name a document gives, where it gives it, and where it must exist.
struct Reference {
  int line = 0;
  std::string text;   // as written
  fs::path resolved;  // the file or folder it must name
};

bool IsRepositoryPath(const std::string& text) {
  static const char* const kPrefixes[] = {"src/",    "include/", "tests/",
                                          "bench/",  "examples/", "docs/",
                                          "scripts/", "python/",  "fuzz/"};
  for (const char* prefix : kPrefixes) {
    if (text.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

// `path`, `path:12`, `path:12-30`, `path#anchor`, `path Function`: the path.
std::string StripLocation(std::string text) {
  text = text.substr(0, text.find_first_of(" \t"));
  text = text.substr(0, text.find('#'));
  static const std::regex kLine(R"(:[0-9]+(-[0-9]+)?$)");
  return std::regex_replace(text, kLine, "");
}

// The relative link targets and the backticked repository paths of
// `document`, outside fenced code blocks.
std::vector<Reference> References(const fs::path& document) {
  static const std::regex kLink(R"(\]\(([^)\s]+)\))");
  static const std::regex kCode("`([^`]+)`");
  static const std::regex kScheme("^[a-zA-Z][a-zA-Z0-9+.-]*:");
  const fs::path root = SourceRoot();
  std::vector<Reference> refs;
  std::istringstream in(testing::ReadText(document));
  std::string line;
  bool fenced = false;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.rfind("```", 0) == 0) {
      fenced = !fenced;
      continue;
    }
    if (fenced) continue;
    for (std::sregex_iterator it(line.begin(), line.end(), kLink), end; it != end; ++it) {
      const std::string target = (*it)[1];
      if (target.empty() || target[0] == '#' || std::regex_search(target, kScheme)) continue;
      const std::string file = target.substr(0, target.find('#'));
      refs.push_back({n, target, document.parent_path() / file});
    }
    for (std::sregex_iterator it(line.begin(), line.end(), kCode), end; it != end; ++it) {
      const std::string code = (*it)[1];
      if (!IsRepositoryPath(code)) continue;
      refs.push_back({n, code, root / StripLocation(code)});
    }
  }
  return refs;
}

TEST(Docs, EveryFileTheDocumentsNameExists) {
  std::size_t checked = 0;
  for (const fs::path& document : DocumentFiles()) {
    const std::string name = document.lexically_relative(SourceRoot()).generic_string();
    for (const Reference& ref : References(document)) {
      ++checked;
      EXPECT_TRUE(fs::exists(ref.resolved))
          << name << ":" << ref.line << " names `" << ref.text << "`, but "
          << ref.resolved.lexically_normal().lexically_relative(SourceRoot()).generic_string()
          << " does not exist";
    }
  }
  // The README and docs/ link to each other and name many source files:
  // a reader that finds none has stopped reading them.
  EXPECT_GT(checked, 50u);
}

// The text of `path`, or of every file below it if it is a folder.
std::string TextUnder(const fs::path& path) {
  if (!fs::is_directory(path)) return fs::is_regular_file(path) ? testing::ReadText(path) : "";
  std::string text;
  for (const auto& e : fs::recursive_directory_iterator(path)) {
    if (e.is_regular_file()) text += testing::ReadText(e.path());
  }
  return text;
}

// A row of the equation table: "| model | MATH.md | `file`, ... | `function`, ... |".
TEST(Docs, EveryFunctionOfTheEquationTableIsInItsFiles) {
  const fs::path index = SourceRoot() / "docs" / "README.md";
  static const std::regex kCode("`([^`]+)`");
  std::istringstream in(testing::ReadText(index));
  std::string line;
  std::size_t checked = 0;
  for (int n = 1; std::getline(in, line); ++n) {
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string cell; std::getline(row, cell, '|');) cells.push_back(cell);
    if (line.rfind("| ", 0) != 0 || cells.size() < 5) continue;
    std::string text;
    for (std::sregex_iterator it(cells[3].begin(), cells[3].end(), kCode), end; it != end;
         ++it) {
      text += TextUnder(SourceRoot() / StripLocation((*it)[1]));
    }
    if (text.empty()) continue;  // the index's own table of documents
    for (std::sregex_iterator it(cells[4].begin(), cells[4].end(), kCode), end; it != end;
         ++it) {
      std::string name = (*it)[1];
      name = name.substr(name.rfind("::") == std::string::npos ? 0 : name.rfind("::") + 2);
      ++checked;
      EXPECT_TRUE(std::regex_search(text, std::regex("\\b" + name + "\\b")))
          << "docs/README.md:" << n << " names `" << (*it)[1] << "`, which none of "
          << cells[3] << " holds";
    }
  }
  EXPECT_GT(checked, 40u);  // the table's rows were read
}

TEST(Docs, TheReadmeIsAPage) {
  const fs::path readme = SourceRoot() / "README.md";
  const std::string text = testing::ReadText(readme);
  const auto lines = std::count(text.begin(), text.end(), '\n');
  EXPECT_LE(lines, 300) << "README.md has " << lines
                        << " lines; the reference belongs in docs/ (cli.md, json.md, "
                           "library.md)";
}

TEST(Docs, TheDocsFolderHasItsIndex) {
  for (const char* name : {"README.md", "cli.md", "json.md", "library.md", "MATH.md"}) {
    EXPECT_TRUE(fs::is_regular_file(SourceRoot() / "docs" / name)) << "docs/" << name;
  }
}

}  // namespace
}  // namespace magcal
