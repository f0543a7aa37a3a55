#include "dem/lab_test.hpp"

#include <algorithm>
#include <cmath>

namespace dem {

LabTestResult lab_test(const PackingSpec& pack, const LabTestSpec& spec, const ContactLaw& law,
                       const BondLaw& bonds, Settings settings, const Domain& domain,
                       const std::vector<Wall>& walls, double density) {
  if (pack.region != PackingSpec::Region::Box) {
    throw InputError("dem.lab needs dem.packing.region = \"box\" (the sample)");
  }
  if (!(spec.stress > 0.0)) {
    throw InputError("key 'dem.lab.stress': the confining stress must be positive");
  }
  const PackingResult pr = make_packing(pack, law, settings, domain, walls, density);
  const double layer = spec.layer > 0.0 ? spec.layer : 2.5 * pack.radius_max;
  const double w = domain.lx(), h = domain.ly(), t = settings.thickness;

  // Platens: 0 bottom, 1 top (full width, the corners theirs), 2 left, 3 right.
  std::vector<BoundaryGroup> platens(4);
  const char* names[4] = {"bottom", "top", "left", "right"};
  const double dirs[4][2] = {{0, 1}, {0, -1}, {1, 0}, {-1, 0}};
  for (int k = 0; k < 4; ++k) {
    platens[k].name = names[k];
    platens[k].dir_x = dirs[k][0];
    platens[k].dir_y = dirs[k][1];
    platens[k].ramp_time = spec.ramp;
    const double f = spec.stress * t * (k < 2 ? w : h - 2.0 * layer);
    platens[k].force_x = f * dirs[k][0];
    platens[k].force_y = f * dirs[k][1];
  }
  const Particles& p0 = pr.particles;
  for (std::size_t i = 0; i < p0.size(); ++i) {
    const double x = p0.x[i], y = p0.y[i];
    int k = -1;
    if (y < domain.ymin + layer) {
      k = 0;
    } else if (y > domain.ymax - layer) {
      k = 1;
    } else if (x < domain.xmin + layer) {
      k = 2;
    } else if (x > domain.xmax - layer) {
      k = 3;
    }
    if (k >= 0) {
      platens[static_cast<std::size_t>(k)].ids.push_back(p0.id[i]);
    }
  }

  // 2. Loaded to sigma_0, the walls behind the platens as stops.
  Settings quiet = settings;
  quiet.local_damping = std::max(settings.local_damping, 0.3);
  quiet.energy_check_every = 0;
  quiet.overlap_tolerance = std::max(settings.overlap_tolerance, 0.5);
  System s1(p0, pr.walls, domain, law, quiet);
  for (const BoundaryGroup& g : platens) {
    s1.add_group(g);
  }
  s1.setup();
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(spec.ramp / s1.dt()));
  s1.run(std::max<std::int64_t>(ramp_steps, 1));
  for (std::int64_t k = 0; k < spec.settle_steps; k += 200) {
    s1.run(200);
    const EnergyLedger l = s1.ledger();
    if (l.kinetic < 1e-4 * l.elastic()) {
      break;
    }
  }

  // 3. Bonded at every contact of that state; the walls go.
  Particles p1 = s1.particles();
  std::fill(p1.vx.begin(), p1.vx.end(), 0.0);
  std::fill(p1.vy.begin(), p1.vy.end(), 0.0);
  std::fill(p1.omega.begin(), p1.omega.end(), 0.0);
  Settings run = settings;
  run.overlap_tolerance = std::max(settings.overlap_tolerance, 0.5);
  run.energy_check_every = 0; // the platens' load path feeds energy in
  System s2(std::move(p1), {}, domain, law, run);
  BondLaw b = bonds;
  b.gap_tolerance = 0.0;
  s2.set_bond_law(b);
  for (BoundaryGroup g : s1.groups()) {
    g.ramp_time = 0.0;
    g.travelled = 0.0;
    g.index.clear();
    s2.add_group(g);
  }
  s2.adopt_contact_history(s1.contact_history());
  s2.setup();

  // 4. Side stress to zero, then the axial stress up until the sample runs away.
  LabTestResult out;
  out.bonds = s2.bonds().size();
  out.width = w;
  out.height = h;
  const double max_stress = spec.max_stress > 0.0 ? spec.max_stress : 20.0 * spec.stress;
  const std::int64_t chunk = 50;
  double last_strain = 0.0;
  int k_chunk = 0; // the first chunks settle the platens onto the bonded sample
  for (;;) {
    const double time = s2.time();
    const double lateral = spec.stress * std::max(0.0, 1.0 - time / spec.unload_time);
    const double axial = spec.stress + spec.rate * std::max(0.0, time - spec.unload_time);
    for (int k = 0; k < 4; ++k) {
      const double f = (k < 2 ? axial * w : lateral * (h - 2.0 * layer)) * t;
      s2.set_group_force(static_cast<std::size_t>(k), f * dirs[k][0], f * dirs[k][1]);
    }
    s2.run(chunk);
    const double strain = (s2.groups()[0].travelled + s2.groups()[1].travelled) / h;
    const double strain_rate = (strain - last_strain) / (static_cast<double>(chunk) * s2.dt());
    last_strain = strain;
    out.time.push_back(s2.time());
    out.axial_stress.push_back(axial);
    out.lateral_stress.push_back(lateral);
    out.axial_strain.push_back(strain);
    out.bonds_broken.push_back(s2.bonds().breaks.size());
    if (strain_rate > spec.failure_strain_rate && k_chunk > 2) {
      out.failed = true;
      break;
    }
    out.peak_axial_stress = axial;
    out.peak_deviator = std::max(out.peak_deviator, axial - lateral);
    ++k_chunk;
    if (axial >= max_stress) {
      break;
    }
  }
  return out;
}

} // namespace dem
