// libFuzzer target: the case-file reader (coupler::Case::parse: TOML, then the schema of every
// component: types, ranges, choices, unknown keys). Input: the text of a case file.
// Property: it returns a Case or throws CaseError (file, line, key, what to do), and a case it
// accepts answers its one required key.
#include "fuzz_common.hpp"

#include "coupler/case_file.hpp"

#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_refusal_only<coupler::CaseError>("Case::parse", [&] {
    const coupler::Case c = coupler::Case::parse(text, "fuzz.toml");
    (void)c.get_string("case.name");
  });
  return 0;
}
