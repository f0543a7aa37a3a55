// The bad-case corpus against the C++ reader: every tests/case_files/**/bad/*.toml names, in its
// first line, the error it must raise ("# expect: CODE KEY line N", no KEY for syntax errors);
// every good/*.toml must load. types/ has its own schema (types/schema) that uses every key type
// of the schema format, so the corpus covers types the spine sections do not use.

#include "coupler/case_file.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path k_root = fs::path(SANDCOSIM_SOURCE_DIR) / "tests" / "case_files";

struct Expectation {
  std::string code, key;
  int line = -1;
};

Expectation read_expectation(const fs::path& file) {
  std::ifstream in(file);
  std::string first;
  std::getline(in, first);
  const std::string tag = "# expect:";
  EXPECT_EQ(first.rfind(tag, 0), 0u) << file << " does not start with '# expect:'";
  std::istringstream words(first.substr(tag.size()));
  std::vector<std::string> w;
  for (std::string s; words >> s;) {
    w.push_back(s);
  }
  Expectation e;
  // CODE [KEY] line N
  if (w.size() == 3 && w[1] == "line") {
    e.code = w[0];
    e.line = std::stoi(w[2]);
  } else if (w.size() == 4 && w[2] == "line") {
    e.code = w[0];
    e.key = w[1];
    e.line = std::stoi(w[3]);
  } else {
    ADD_FAILURE() << file << ": cannot read the expectation '" << first << "'";
  }
  return e;
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".toml") {
      out.push_back(entry.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// Points the reader at a schema folder for the life of the object.
class SchemaDir {
public:
  explicit SchemaDir(const fs::path& dir) {
    if (const char* old = std::getenv("SANDCOSIM_SCHEMA_DIR")) {
      old_ = old;
    }
    if (dir.empty()) {
      unsetenv("SANDCOSIM_SCHEMA_DIR");
    } else {
      setenv("SANDCOSIM_SCHEMA_DIR", dir.c_str(), 1);
    }
  }
  ~SchemaDir() {
    if (old_.empty()) {
      unsetenv("SANDCOSIM_SCHEMA_DIR");
    } else {
      setenv("SANDCOSIM_SCHEMA_DIR", old_.c_str(), 1);
    }
  }

private:
  std::string old_;
};

struct Corpus {
  fs::path cases;  // folder of *.toml
  fs::path schema; // "" = the default schema
};

void check_bad(const Corpus& corpus) {
  SchemaDir schema(corpus.schema);
  const auto files = files_in(corpus.cases);
  ASSERT_FALSE(files.empty()) << corpus.cases;
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const Expectation want = read_expectation(f);
    try {
      coupler::Case::load(f);
      ADD_FAILURE() << f << " was accepted; expected " << want.code;
    } catch (const coupler::CaseError& e) {
      EXPECT_EQ(e.code(), want.code) << e.what();
      EXPECT_EQ(e.key(), want.key) << e.what();
      EXPECT_EQ(e.line(), want.line) << e.what();
      EXPECT_EQ(e.file(), f.string());
      // The message is what a user reads: it must say where and what.
      const std::string where = f.string() + ":" + std::to_string(want.line) + ": ";
      EXPECT_EQ(std::string(e.what()).rfind(where, 0), 0u) << e.what();
      if (!want.key.empty()) {
        EXPECT_NE(std::string(e.what()).find("key '" + want.key + "': "), std::string::npos);
      }
      if (want.code != "syntax" && want.code != "unknown_key") {
        EXPECT_NE(e.message().find("expected "), std::string::npos) << e.what();
      }
      if (want.code == "wrong_type" || want.code == "out_of_range" || want.code == "bad_choice") {
        EXPECT_NE(e.message().find(", got "), std::string::npos) << e.what();
      }
    }
  }
}

void check_good(const Corpus& corpus) {
  SchemaDir schema(corpus.schema);
  const auto files = files_in(corpus.cases);
  ASSERT_FALSE(files.empty()) << corpus.cases;
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    try {
      const coupler::Case c = coupler::Case::load(f);
      EXPECT_EQ(c.get_i64("schema"), 1);
    } catch (const coupler::CaseError& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

} // namespace

TEST(CaseCorpus, BadSpineCasesRaiseTheExpectedError) {
  check_bad({k_root / "bad", ""});
}

TEST(CaseCorpus, GoodSpineCasesLoad) {
  check_good({k_root / "good", ""});
}

TEST(CaseCorpus, BadTypeCasesRaiseTheExpectedError) {
  check_bad({k_root / "types" / "bad", k_root / "types" / "schema"});
}

TEST(CaseCorpus, GoodTypeCasesLoad) {
  check_good({k_root / "types" / "good", k_root / "types" / "schema"});
}

TEST(CaseCorpus, CoversEveryErrorCode) {
  std::vector<std::string> seen;
  for (const fs::path& dir : {k_root / "bad", k_root / "types" / "bad"}) {
    for (const fs::path& f : files_in(dir)) {
      seen.push_back(read_expectation(f).code);
    }
  }
  for (const char* code : {"syntax", "unknown_key", "wrong_type", "out_of_range", "bad_choice",
                           "missing_key", "bad_schema_version", "inconsistent"}) {
    EXPECT_NE(std::find(seen.begin(), seen.end(), code), seen.end()) << code;
  }
  EXPECT_GE(seen.size(), 25u);
}
