#include <nlharvest/simulate.hpp>
#include <cstdio>

int main() {
  using namespace nlh;
  const double m = 1.0, wn = 2 * pi;  // kg, rad/s
  // polynomial damping (c1 lost, c3 harvested) + Coulomb friction on a linear spring, Table 4
  Oscillator harvester(m, Forces(LinearViscous{0.77, Power::lost}, CubicViscous{0.0195}, CoulombFriction{1.0}),
                       LinearSpring{m * wn * wn}, harmonic_base(BaseAmplitude_m{0.246}, BaseFrequency_rad_s{wn}));
  const SteadyState s = steady_state(harvester);        // exact stick-slip, automatic integrator choice
  const FirstHarmonic hb = solve_first_harmonic(harvester);
  std::printf("Z = %.4f m (first-harmonic HB %.4f m), P_harvest = %.4f W, P_loss = %.4f W\n", s.Z, hb.Z,
              s.P_harvest, s.P_loss);
  return s.energy_imbalance < 1e-6 ? 0 : 1;
}
