// A packing that cannot be placed says why: what the grains would cover of the region at full
// size, and for compression the number of grains that fits at its ~0.8 solid fraction.

#include "dem/packing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

namespace {

using namespace dem;

std::string refusal(std::int64_t n, PackingSpec::Method method) {
  PackingSpec spec;
  spec.n = n;
  spec.radius_min = 5e-4; // one size: the region's cover is exact
  spec.radius_max = 5e-4;
  spec.region = PackingSpec::Region::Annulus;
  spec.inner_radius = 0.005;
  spec.outer_radius = 0.025;
  spec.method = method;
  spec.seed = 1;
  spec.settle_steps = 10;
  ContactLaw law;
  law.kn = 1e6;
  Settings set;
  set.thickness = 1.0;
  const Domain dom{-0.03, 0.03, -0.03, 0.03, false, false};
  try {
    make_packing(spec, law, set, dom, {}, 2650.0);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DemPacking, AnOverfilledRegionNamesWhatFits) {
  // 20,000 grains of 0.5 mm in the annulus 5-25 mm: pi (0.025^2 - 0.005^2) = 1.885e-3 m^2
  // against 20,000 pi 0.0005^2 = 1.571e-2 m^2, 8.33 times it; at 0.8 about 1,920 fit.
  const std::string m = refusal(20000, PackingSpec::Method::Compression);
  EXPECT_NE(m.find("cannot place 20000 grains"), std::string::npos) << m;
  EXPECT_NE(m.find("would cover 8.33 of the region's 0.00188 m^2"), std::string::npos) << m;
  EXPECT_NE(m.find("lower dem.packing.n to about 1920"), std::string::npos) << m;
  // Placed full size (gravity): compression is the way out.
  const std::string g = refusal(20000, PackingSpec::Method::Gravity);
  EXPECT_NE(g.find("method = \"compression\""), std::string::npos) << g;
}

TEST(DemPacking, AFillableRegionIsPlaced) {
  // The same region at half its jamming fraction (960 grains, 0.4): placed, no error.
  EXPECT_EQ(refusal(960, PackingSpec::Method::Compression), "");
}

} // namespace
