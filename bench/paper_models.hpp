// The six harvester models of Section 2 (Tables 3 and 4) as concrete nlharvest
// oscillators, and the plain description of each that the peers read from
// cases.csv (so the peers never include nlharvest).
#pragma once
#include <array>
#include <string>

#include <nlharvest/nlharvest.hpp>

namespace bench {

constexpr double m = 1.0;                       // kg
constexpr double wn = 2.0 * nlh::pi;            // rad/s
constexpr double k = m * wn * wn;               // N/m (4 pi^2)
constexpr double Ymax = 0.246;                  // m

/// Coefficients of one model: c1 z' + c3 z'^3 + fs sgn(z') + k z; c1 harvested or lost.
struct ModelSpec {
  const char* name;
  double c1;
  bool c1_harvested;
  double c3;
  double fs;
};

inline const std::array<ModelSpec, 6>& paper_models() {
  static const std::array<ModelSpec, 6> models = {{
      {"linear", 1.55, true, 0.0, 0.0},
      {"cubic", 0.0, true, 0.052, 0.0},
      {"polynomial", 0.77, false, 0.0263, 0.0},
      {"linear+coulomb", 1.347, true, 0.0, 1.0},
      {"cubic+coulomb", 0.0, true, 0.046, 1.0},
      {"polynomial+coulomb", 0.77, false, 0.0195, 1.0},
  }};
  return models;
}

/// Calls f(oscillator) with model `id` (0..5) built as a user of the library
/// would write it: only the laws the model has, in its own oscillator type.
template <class F>
void with_model(int id, double Y, double w, F&& f) {
  using namespace nlh;
  const ModelSpec& s = paper_models()[std::size_t(id)];
  const HarmonicBase base{Y, w, 0.0};
  const Power c1_power = s.c1_harvested ? Power::harvested : Power::lost;
  switch (id) {
    case 0: f(Oscillator(m, LinearViscous{s.c1, c1_power}, LinearSpring{k}, base)); break;
    case 1: f(Oscillator(m, CubicViscous{s.c3}, LinearSpring{k}, base)); break;
    case 2: f(Oscillator(m, Forces(LinearViscous{s.c1, c1_power}, CubicViscous{s.c3}), LinearSpring{k}, base)); break;
    case 3: f(Oscillator(m, Forces(LinearViscous{s.c1, c1_power}, CoulombFriction{s.fs}), LinearSpring{k}, base)); break;
    case 4: f(Oscillator(m, Forces(CubicViscous{s.c3}, CoulombFriction{s.fs}), LinearSpring{k}, base)); break;
    case 5:
      f(Oscillator(m, Forces(LinearViscous{s.c1, c1_power}, CubicViscous{s.c3}, CoulombFriction{s.fs}),
                   LinearSpring{k}, base));
      break;
    default: throw std::invalid_argument("model id out of range: " + std::to_string(id));
  }
}

}  // namespace bench
