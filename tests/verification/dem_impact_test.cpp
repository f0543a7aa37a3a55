// Normal and oblique impacts, Hertz contact time, a disc on an incline, stability at the
// critical step: the DEM against closed-form answers.

#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

using namespace dem;
constexpr double kPi = std::numbers::pi;
constexpr double kR = 1.0e-3, kRho = 2650.0, kT = 1.0e-3; // m, kg/m^3, m
const double kMass = kRho * kPi * kR * kR * kT;           // kg

ContactLaw hooke(double kn, double e) {
  ContactLaw law;
  law.kn = kn;
  law.damping = e < 1.0 ? DampingModel::Restitution : DampingModel::None;
  law.restitution = e;
  return law;
}

Domain big_box() {
  return Domain{-1.0, 1.0, -1.0, 1.0, false, false};
}

struct Impact {
  double t_contact = 0.0; // s, from the interpolated zero crossings of the overlap
  double v_after = 0.0;   // m/s, relative normal velocity after (positive = separating)
  double vt_after = 0.0, omega_after = 0.0;
};

// Steps until the overlap has come and gone; overlap() gives the current overlap (m).
template <class Overlap, class Normal>
Impact run_impact(System& s, Overlap overlap, Normal normal_velocity, int max_steps) {
  Impact out;
  double prev = overlap(), t_in = -1.0;
  for (int k = 0; k < max_steps; ++k) {
    s.step();
    const double now = overlap();
    if (prev <= 0.0 && now > 0.0 && t_in < 0.0) {
      t_in = s.time() - s.dt() * now / (now - prev);
    }
    if (prev > 0.0 && now <= 0.0 && t_in >= 0.0) {
      const double t_out = s.time() - s.dt() * now / (now - prev);
      out.t_contact = t_out - t_in;
      s.step(); // one free step so the velocity is the post-impact one
      out.v_after = normal_velocity();
      return out;
    }
    prev = now;
  }
  ADD_FAILURE() << "contact did not end in " << max_steps << " steps";
  return out;
}

// Two equal discs approaching head-on at +-v.
Impact disc_disc(double e, double steps_per_contact) {
  const double kn = 1.0e4, v = 0.1;
  const double m_eff = 0.5 * kMass, w0 = std::sqrt(kn / m_eff);
  const ContactLaw law = hooke(kn, e);
  const double zeta = law.damping_ratio();
  const double tc = kPi / (w0 * std::sqrt(1 - zeta * zeta));
  Particles p;
  p.add_disc(0, -kR - 2e-5, 0.0, kR, kRho, kT, v, 0.0);
  p.add_disc(1, kR + 2e-5, 0.0, kR, kRho, kT, -v, 0.0);
  Settings set;
  set.thickness = kT;
  set.dt = tc / steps_per_contact;
  System s(std::move(p), {}, big_box(), law, set);
  s.setup();
  auto gap = [&] {
    const auto& q = s.particles();
    return 2 * kR - std::abs(q.x[1] - q.x[0]);
  };
  auto vrel = [&] {
    const auto& q = s.particles();
    const std::size_t a = q.id[0] == 0 ? 0 : 1, b = 1 - a;
    return q.vx[b] - q.vx[a];
  };
  return run_impact(s, gap, vrel, 100000);
}

TEST(DemImpact, DiscDiscRestitutionAndDurationMatchSpringDashpot) {
  const double kn = 1.0e4, e = 0.5, v = 0.1;
  const double w0 = std::sqrt(kn / (0.5 * kMass));
  const double zeta = hooke(kn, e).damping_ratio();
  const double tc = kPi / (w0 * std::sqrt(1 - zeta * zeta));
  double last_err = 1.0;
  for (double n : {50.0, 100.0, 200.0}) {
    const Impact r = disc_disc(e, n);
    const double err_e = std::abs(r.v_after / (2 * v) - e) / e;
    const double err_t = std::abs(r.t_contact - tc) / tc;
    if (n == 50.0) {
      // The bound at t_c/dt = 50.
      EXPECT_LT(err_e, 0.02) << "restitution " << r.v_after / (2 * v);
      EXPECT_LT(err_t, 0.02) << "duration " << r.t_contact << " vs " << tc;
    }
    // Discretisation error must fall with dt (a first-order damping term dominates it).
    EXPECT_LT(err_e + err_t, last_err + 1e-12) << "at t_c/dt = " << n;
    last_err = err_e + err_t;
  }
}

TEST(DemImpact, DiscWallRestitutionAndDurationMatchSpringDashpot) {
  const double kn = 1.0e4, e = 0.5, v = 0.2;
  const ContactLaw law = hooke(kn, e);
  const double w0 = std::sqrt(kn / kMass), zeta = law.damping_ratio();
  const double tc = kPi / (w0 * std::sqrt(1 - zeta * zeta));
  Particles p;
  p.add_disc(0, 0.0, kR + 1e-5, kR, kRho, kT, 0.0, -v);
  Settings set;
  set.thickness = kT;
  set.dt = tc / 50.0;
  System s(std::move(p), {Wall::line(0, 0, 0, 1)}, big_box(), law, set);
  s.setup();
  const Impact r = run_impact(
      s, [&] { return kR - s.particles().y[0]; }, [&] { return s.particles().vy[0]; }, 100000);
  EXPECT_NEAR(r.v_after / v, e, 0.02 * e); // the 2 % at t_c/dt = 50
  EXPECT_NEAR(r.t_contact, tc, 0.02 * tc);
}

TEST(DemImpact, HertzContactTimeMatchesTheory) {
  ContactLaw law;
  law.normal = NormalModel::Hertz;
  law.youngs_modulus = 7.0e7;
  law.poisson_ratio = 0.3;
  const double e_star = law.hertz_effective_modulus();
  const double v = 0.2, m_eff = 0.5 * kMass, r_eff = 0.5 * kR; // v: relative speed
  const double t_h = 2.87 * std::pow(m_eff * m_eff / (r_eff * e_star * e_star * v), 0.2);
  Particles p;
  p.add_disc(0, -kR - 1e-5, 0.0, kR, kRho, kT, 0.5 * v, 0.0);
  p.add_disc(1, kR + 1e-5, 0.0, kR, kRho, kT, -0.5 * v, 0.0);
  Settings set;
  set.thickness = kT;
  set.dt = t_h / 200.0;
  System s(std::move(p), {}, big_box(), law, set);
  s.setup();
  const Impact r = run_impact(
      s, [&] { return 2 * kR - std::abs(s.particles().x[1] - s.particles().x[0]); },
      [&] { return std::abs(s.particles().vx[1] - s.particles().vx[0]); }, 100000);
  // 2.87 is 2.8683 rounded (0.06 %); at 200 steps per contact the integration adds < 0.2 %.
  EXPECT_NEAR(r.t_contact / t_h, 1.0, 0.005);
  EXPECT_NEAR(r.v_after / v, 1.0, 0.005); // elastic: no damping
}

struct Incline {
  double accel, slip_rate; // m/s^2, |v + omega r| / |v| at the end
};

Incline incline(double theta, double mu) {
  const double g = 9.81;
  ContactLaw law = hooke(1.0e4, 0.3);
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 2.0 / 7.0 * law.kn;
  law.gamma_t = 50.0;
  law.mu = mu;
  Settings set;
  set.thickness = kT;
  set.gravity_x = g * std::sin(theta); // the incline is the floor, gravity is tilted
  set.gravity_y = -g * std::cos(theta);
  Particles p;
  const double sag = kMass * g * std::cos(theta) / law.kn;
  p.add_disc(0, 0.0, kR - sag, kR, kRho, kT);
  System s(std::move(p), {Wall::line(0, 0, 0, 1)}, Domain{-1, 10, -1, 1, false, false}, law, set);
  s.setup();
  // Let the normal vibration die, then fit the velocity's slope over a later interval.
  const double t1 = 0.02, t2 = 0.06;
  while (s.time() < t1) {
    s.step();
  }
  const double v1 = s.particles().vx[0], time1 = s.time();
  while (s.time() < t2) {
    s.step();
  }
  const double v2 = s.particles().vx[0];
  const double slip = std::abs(v2 + s.particles().omega[0] * kR) / std::abs(v2);
  return {(v2 - v1) / (s.time() - time1), slip};
}

TEST(DemImpact, DiscOnInclineRollsWithoutSlipWhenFrictionSuffices) {
  const double theta = 30.0 * kPi / 180.0, g = 9.81;
  const double mu = 0.5; // >= tan(30 deg)/3 = 0.19
  const Incline r = incline(theta, mu);
  EXPECT_NEAR(r.accel, 2.0 / 3.0 * g * std::sin(theta), 0.01 * g); // 1 %: spring vibration
  EXPECT_LT(r.slip_rate, 1e-3); // the tangential spring only stretches, it does not slide
}

TEST(DemImpact, DiscOnInclineSlipsWhenFrictionIsTooLow) {
  const double theta = 30.0 * kPi / 180.0, g = 9.81;
  const double mu = 0.1; // < tan(30 deg)/3
  const Incline r = incline(theta, mu);
  EXPECT_NEAR(r.accel, g * (std::sin(theta) - mu * std::cos(theta)), 0.01 * g);
  EXPECT_GT(r.slip_rate, 0.1);
}

// A disc hits a wall obliquely: v_n down, v_t along the wall, no spin, elastic normal.
Impact oblique(double vn, double vt, double mu) {
  ContactLaw law = hooke(1.0e4, 1.0);
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 2.0 / 7.0 * law.kn;
  law.mu = mu;
  Particles p;
  p.add_disc(0, 0.0, kR + 1e-6, kR, kRho, kT, vt, -vn);
  Settings set;
  set.thickness = kT;
  set.dt = 1e-7; // ~600 steps per contact
  System s(std::move(p), {Wall::line(0, 0, 0, 1)}, big_box(), law, set);
  s.setup();
  Impact r = run_impact(
      s, [&] { return kR - s.particles().y[0]; }, [&] { return s.particles().vy[0]; }, 100000);
  r.vt_after = s.particles().vx[0];
  r.omega_after = s.particles().omega[0];
  return r;
}

TEST(DemImpact, ObliqueImpactSlidingMatchesCoulombImpulse) {
  // Gross sliding throughout (slip speed 20 mu v_n > 3 mu (1+e) v_n): the tangential impulse
  // is mu times the normal one, m (1 + e) v_n with e = 1.
  const double vn = 0.1, mu = 0.2, vt = 20 * mu * vn;
  const Impact r = oblique(vn, vt, mu);
  const double dv = mu * 2.0 * vn;
  EXPECT_NEAR(r.v_after, vn, 1e-3 * vn);
  // 1 %: the first steps load the tangential spring before the slider caps it.
  EXPECT_NEAR(r.vt_after, vt - dv, 0.01 * dv);
  EXPECT_NEAR(r.omega_after, -2.0 * dv / kR, 0.01 * 2.0 * dv / kR);
}

TEST(DemImpact, ObliqueImpactStickingKeepsAngularMomentumAboutContact) {
  // Low slip speed: the contact sticks (rigid theory: v_t' = 2/3 v_t for a disc; the elastic
  // tangential spring makes it bounce back instead). Whatever the regime, the impulse acts at
  // the contact point (omega' r = 2 (v_t' - v_t)) and stays inside the friction cone.
  const double vn = 0.1, mu = 0.5, vt = 0.02;
  const Impact r = oblique(vn, vt, mu);
  const double dvt = r.vt_after - vt;
  EXPECT_NEAR(r.omega_after * kR, 2.0 * dvt, 1e-9 + 1e-6 * std::abs(dvt));
  EXPECT_LE(std::abs(dvt), mu * 2.0 * vn * (1 + 1e-9));
  EXPECT_GT(std::abs(dvt), 0.1 * vt); // friction acted
}

// A disc resting under gravity on a fixed disc: one contact, m_eff = m.
System resting(double dt_factor, bool force) {
  Particles p;
  p.add_disc(0, 0.0, 0.0, kR, kRho, kT);
  p.add_disc(1, 0.0, 2 * kR, kR, kRho, kT);
  p.inv_mass[0] = 0.0; // the base does not move
  p.inv_inertia[0] = 0.0;
  Settings set;
  set.thickness = kT;
  set.gravity_y = -9.81;
  set.allow_supercritical = force;
  // dt from the case: first learn dt_crit with an automatic step, then ask for a multiple.
  System probe(p, {}, big_box(), hooke(1.0e4, 1.0), set);
  probe.setup();
  set.dt = dt_factor * probe.dt_crit();
  return System(p, {}, big_box(), hooke(1.0e4, 1.0), set);
}

TEST(DemImpact, SingleContactIsStableJustBelowTheCriticalStep) {
  System s = resting(0.9, false);
  s.setup();
  EXPECT_NO_THROW(s.run(20000));
  // Undamped: the disc keeps oscillating about the rest overlap m g / kn without gaining.
  const double sag = kMass * 9.81 / 1.0e4;
  EXPECT_LT(std::abs(s.particles().y[s.particles().id[0] == 1 ? 0 : 1] - 2 * kR), 10 * sag);
}

TEST(DemImpact, SupercriticalStepIsRefusedUnlessForced) {
  System s = resting(1.1, false);
  EXPECT_THROW(s.setup(), InputError);
}

TEST(DemImpact, SupercriticalStepIsStoppedBeforeNaN) {
  System s = resting(1.1, true);
  s.setup();
  bool stopped = false;
  try {
    s.run(20000);
  } catch (const InstabilityError& e) {
    stopped = true;
    EXPECT_NE(std::string(e.what()).find("energy grew"), std::string::npos);
  }
  EXPECT_TRUE(stopped);
  for (double v : s.particles().vy) {
    EXPECT_TRUE(std::isfinite(v));
  }
  EXPECT_LT(s.step_index(), 2000); // caught early, long before any overflow
}

} // namespace
