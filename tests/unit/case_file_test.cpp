// coupler::Case: the getters, defaults, path handling and error format, on cases given as text.
// The corpus tests (tests/case_files) cover the validation rules file by file.

#include "coupler/case_file.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <toml++/toml.h>
#include <unistd.h>

namespace {

const std::string k_minimal = R"(schema = 1
[case]
name = "unit"
[coupling]
windows = 7
)";

coupler::CaseError error_of(const std::string& text) {
  try {
    coupler::Case::parse(text, "unit.toml");
  } catch (const coupler::CaseError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return coupler::CaseError("", 0, "", "", "");
}

} // namespace

TEST(CaseFile, GettersReturnValuesAndDefaults) {
  const auto c = coupler::Case::parse(k_minimal, "cases/unit/case.toml");
  EXPECT_EQ(c.get_i64("coupling.windows"), 7);
  EXPECT_EQ(c.get_i64("coupling.exchange_every"), 10);
  EXPECT_EQ(c.get_string("coupling.transport"), "ipc");
  EXPECT_EQ(c.get_f64("coupling.heartbeat_interval"), 0.5);
  EXPECT_EQ(c.get_f64("coupling.windows"), 7.0); // an integer read as a float is allowed
  EXPECT_FALSE(c.get_bool("participants.dem.attach"));
  EXPECT_EQ(c.get_string("participants.dem.program"), "dem_solver");
  EXPECT_EQ(c.get_string("participants.fluid.program"), "flow_solver");
  EXPECT_TRUE(c.get_string_array("participants.fluid.args").empty());
  EXPECT_EQ(c.get_string("checks.inventory.action"), "fail");
  EXPECT_EQ(c.get_f64("checks.fluid_mass.tolerance"), 1e-8);
  EXPECT_TRUE(c.has("case.description"));
  EXPECT_FALSE(c.has("participants.shadow"));
  EXPECT_TRUE(c.table()["checks"]["solid_volume"].is_table());
}

TEST(CaseFile, FloatKeysHoldFloatsEvenWhenWrittenAsIntegers) {
  const auto c = coupler::Case::parse(k_minimal + "peer_timeout = 12\n", "cases/unit/case.toml");
  EXPECT_TRUE(c.table()["coupling"]["peer_timeout"].is_floating_point());
  EXPECT_EQ(c.get_f64("coupling.peer_timeout"), 12.0);
  EXPECT_TRUE(c.table()["coupling"]["windows"].is_integer());
}

TEST(CaseFile, GettersRefuseAbsentKeysAndOtherTypes) {
  const auto c = coupler::Case::parse(k_minimal, "unit.toml");
  try {
    (void)c.get_string("participants.shadow.program");
    FAIL() << "absent key was returned";
  } catch (const coupler::CaseError& e) {
    EXPECT_EQ(e.code(), "missing_key");
    EXPECT_EQ(e.key(), "participants.shadow.program");
  }
  try {
    (void)c.get_i64("coupling.transport");
    FAIL() << "a string was returned as an integer";
  } catch (const coupler::CaseError& e) {
    EXPECT_EQ(e.code(), "wrong_type");
    EXPECT_NE(std::string(e.what()).find("expected an integer, got \"ipc\""), std::string::npos);
  }
}

TEST(CaseFile, ArraysOfStrings) {
  const auto c = coupler::Case::parse(k_minimal + "[participants.dem]\nargs = [\"-v\", \"x y\"]\n",
                                      "unit.toml");
  EXPECT_EQ(c.get_string_array("participants.dem.args"), (std::vector<std::string>{"-v", "x y"}));
}

TEST(CaseFile, ErrorTextNamesFileLineKeyAndWhatWasFound) {
  const auto e = error_of(k_minimal + "exchange_every = -3\n");
  EXPECT_STREQ(e.what(),
               "unit.toml:6: key 'coupling.exchange_every': expected an integer >= 1 or \"auto\", "
               "got -3");
  EXPECT_EQ(e.file(), "unit.toml");
  EXPECT_EQ(e.line(), 6);
  EXPECT_EQ(e.key(), "coupling.exchange_every");
  EXPECT_EQ(e.code(), "out_of_range");
}

TEST(CaseFile, SyntaxErrorsCarryTheParsersLine) {
  const auto e = error_of("schema = 1\n[case]\nname = \"x\"\n[coupling\nwindows = 3\n");
  EXPECT_EQ(e.code(), "syntax");
  EXPECT_EQ(e.line(), 4);
  EXPECT_EQ(std::string(e.what()).rfind("unit.toml:4: TOML syntax error: ", 0), 0u) << e.what();
}

TEST(CaseFile, TheEarliestErrorInTheFileIsReported) {
  const auto e = error_of("schema = 1\n[coupling]\nwindows = 0\n[case]\nname = 3\n");
  EXPECT_EQ(e.key(), "coupling.windows");
  EXPECT_EQ(e.line(), 3);
}

TEST(CaseFile, FloatsPrintAsPythonReprDoes) {
  // The Python reader prints with repr(); identical JSON needs identical float text.
  const auto c = coupler::Case::parse(k_minimal + R"([checks]
solid_volume.tolerance = 1e16
fluid_mass.tolerance = 1e15
action_reaction.tolerance = 0.0001
inventory.tolerance = 1.5e-5
shadow_pressure.tolerance = 123.456
)",
                                      "unit.toml");
  const std::string json = c.to_json();
  for (const char* want : {R"("solid_volume":{"action":"fail","tolerance":1e+16})",
                           R"("fluid_mass":{"action":"fail","tolerance":1000000000000000.0})",
                           R"("action_reaction":{"action":"fail","tolerance":0.0001})",
                           R"("inventory":{"action":"fail","tolerance":1.5e-05})",
                           R"("shadow_pressure":{"action":"warn","tolerance":123.456})",
                           R"("heartbeat_interval":0.5,)", R"("peer_timeout":30.0,)"}) {
    EXPECT_NE(json.find(want), std::string::npos) << want << "\nin " << json;
  }
}

TEST(CaseFile, RelativePathsResolveAgainstTheCaseFolder) {
  const auto c = coupler::Case::parse(k_minimal, "/data/cases/well/case.toml");
  EXPECT_EQ(c.path(), std::filesystem::path("/data/cases/well/case.toml"));
  EXPECT_EQ(c.dir(), std::filesystem::path("/data/cases/well"));
  EXPECT_EQ(c.resolve("mesh/well.msh"), std::filesystem::path("/data/cases/well/mesh/well.msh"));
  EXPECT_EQ(c.resolve("../shared/p.h5"), std::filesystem::path("/data/cases/shared/p.h5"));
  EXPECT_EQ(c.resolve("/abs/x.msh"), std::filesystem::path("/abs/x.msh"));
}

TEST(CaseFile, LoadReadsAFileAndNamesItInErrors) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("case_file_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "case.toml";
  {
    std::FILE* f = std::fopen(file.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs((k_minimal + "transport = \"udp\"\n").c_str(), f);
    std::fclose(f);
  }
  try {
    coupler::Case::load(file);
    FAIL() << "accepted transport = udp";
  } catch (const coupler::CaseError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_EQ(e.code(), "bad_choice");
    EXPECT_EQ(e.message(), "expected one of \"ipc\", \"tcp\", got \"udp\"");
  }
  EXPECT_THROW(coupler::Case::load(dir / "missing.toml"), coupler::CaseError);
  std::filesystem::remove_all(dir);
}

TEST(CaseFile, SchemaDirectoryCanBeOverriddenFromTheEnvironment) {
  const std::string types = std::string(SANDCOSIM_SOURCE_DIR) + "/tests/case_files/types/schema";
  setenv("SANDCOSIM_SCHEMA_DIR", types.c_str(), 1);
  const auto c = coupler::Case::parse("schema = 1\n[t]\n", "t.toml");
  const auto g = coupler::Case::parse(
      "schema = 1\n[t]\n[[t.groups]]\nname = \"a\"\n[[t.groups]]\nname = \"b\"\nforce = [1, 2]\n",
      "t.toml");
  unsetenv("SANDCOSIM_SCHEMA_DIR");
  EXPECT_EQ(g.get_string("t.groups[1].name"), "b");
  EXPECT_EQ(g.get_f64_array("t.groups[1].force"), (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(g.get_f64_array("t.groups[0].force"), (std::vector<double>{0.0, 0.0}));
  EXPECT_FALSE(g.has("t.groups[2]"));
  EXPECT_TRUE(g.table()["t"]["groups"].is_array_of_tables());
  EXPECT_EQ(c.get_f64_array("t.af"), (std::vector<double>{0.0, 1.5}));
  EXPECT_EQ(c.get_string("t.label"), "L1");
  EXPECT_FALSE(c.has("t.optional"));
  EXPECT_THROW(coupler::Case::parse("schema = 1\n[t]\n", "t.toml"), coupler::CaseError)
      << "back on the real schema, [t] is an unknown section";
}

TEST(CaseFile, BrokenSchemaEntriesAreRefused) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("case_schema_test_" + std::to_string(::getpid()));
  const std::vector<std::pair<std::string, std::string>> entries = {
      {"[keys.a]\ntype = \"integer\"\nmaximum = 3\n", "keys.a.maximum"},
      {"[keys.a]\ntype = \"int\"\n", "keys.a.type"},
      {"[keys.a]\ntype = \"integer\"\ndefault = \"x\"\n", "keys.a.default"},
      {"[keys.a]\ntype = \"integer\"\nmin = 1\ndefault = 0\n", "keys.a.default"}};
  int n = 0;
  for (const auto& [body, key] : entries) {
    // A fresh folder each time: schemas are cached per folder.
    const auto d = dir / std::to_string(n++);
    std::filesystem::create_directories(d);
    std::FILE* f = std::fopen((d / "s.toml").c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(("[section]\nname = \"s\"\n" + body).c_str(), f);
    std::fclose(f);
    setenv("SANDCOSIM_SCHEMA_DIR", d.c_str(), 1);
    try {
      coupler::Case::parse("schema = 1\n", "x.toml");
      ADD_FAILURE() << "schema accepted: " << body;
    } catch (const coupler::CaseError& e) {
      EXPECT_EQ(e.code(), "invalid_schema") << e.what();
      EXPECT_EQ(e.key(), key) << e.what();
      EXPECT_EQ(e.file(), (d / "s.toml").string());
    }
    unsetenv("SANDCOSIM_SCHEMA_DIR");
  }
  std::filesystem::remove_all(dir);
}

TEST(CaseFile, UnknownKeysSuggestTheNearestKnownOne) {
  const auto e = error_of(k_minimal + "hearbeat_interval = 1.0\n");
  EXPECT_EQ(e.code(), "unknown_key");
  EXPECT_EQ(e.key(), "coupling.hearbeat_interval");
  EXPECT_NE(e.message().find("did you mean 'heartbeat_interval'?"), std::string::npos)
      << e.message();
  // Nothing is near "zzz": no guess, only the list.
  const auto f = error_of(k_minimal + "zzz = 1\n");
  EXPECT_EQ(f.message().find("did you mean"), std::string::npos) << f.message();
  EXPECT_NE(
      f.message().find(
          "expected one of: address, attach_timeout, auto, checkpoint_every, exchange_every,"),
      std::string::npos);
}
