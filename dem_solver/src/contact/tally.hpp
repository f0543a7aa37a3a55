#pragma once
// Energy figures a force evaluation adds up (J), reduced over threads.

namespace dem::contact {

struct Tally {
  double elastic_normal = 0.0;
  double elastic_tangential = 0.0;
  double dissipated_normal = 0.0;
  double dissipated_tangential = 0.0;
  double dissipated_rolling = 0.0;
};

} // namespace dem::contact
