// Exact Riemann solver, Toro ch. 4 (equation numbers of the 3rd edition, 2009).
#include "sphark/analysis/riemann.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace sphark::analysis {
namespace {

constexpr double kTolerance = 1e-14;  // relative pressure change CHA of (4.45)
constexpr int kMaxIterations = 100;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

[[noreturn]] void reject(const std::string& what, double value, const std::string& why) {
  std::ostringstream message;
  message.precision(17);
  message << "solve_riemann: " << what << " = " << value << " " << why;
  throw std::invalid_argument(message.str());
}

void validate(const PrimitiveState& s, const std::string& side) {
  if (!std::isfinite(s.density) || s.density < 0.0)
    reject(side + " density", s.density, "must be finite and >= 0");
  if (!std::isfinite(s.pressure) || s.pressure < 0.0)
    reject(side + " pressure", s.pressure, "must be finite and >= 0");
  if (!std::isfinite(s.velocity)) reject(side + " velocity", s.velocity, "must be finite");
  if (s.density == 0.0 && s.pressure != 0.0)
    reject(side + " pressure", s.pressure, "must be 0 for a vacuum state (density 0)");
}

double sound_speed(const PrimitiveState& s, double gamma) {
  return s.density > 0.0 ? std::sqrt(gamma * s.pressure / s.density) : 0.0;
}

// One side K of the problem with its data-dependent constants A_K, B_K (4.8).
struct Side {
  double rho, u, p, c, A, B;
  Side(const PrimitiveState& s, double gamma)
      : rho(s.density), u(s.velocity), p(s.pressure), c(sound_speed(s, gamma)),
        A(2.0 / ((gamma + 1.0) * s.density)), B((gamma - 1.0) / (gamma + 1.0) * s.pressure) {}
};

// f_K(p) of (4.6)/(4.7), p·f_K'(p) (its derivative with respect to ln p, from (4.37)) and
// the size of the terms f_K is the difference of, which sets its rounding error; p > 0.
// Written for ln p, the rarefaction slope (c_K/γ)(p/p_K)^((γ−1)/2γ) cannot overflow.
struct PressureFunction {
  double f, slope, size;
};
PressureFunction pressure_function(double p, const Side& k, double gamma) {
  if (p > k.p) {  // shock
    const double root = std::sqrt(k.A / (p + k.B));
    return {(p - k.p) * root, p * root * (1.0 - 0.5 * (p - k.p) / (p + k.B)), (p + k.p) * root};
  }
  const double power = std::pow(p / k.p, 0.5 * (gamma - 1.0) / gamma);  // rarefaction, p_K > 0
  const double scale = 2.0 * k.c / (gamma - 1.0);
  return {scale * (power - 1.0), k.c / gamma * power, scale * (power + 1.0)};
}

// Starting guess: PVRS (4.47) where it is good, else two-rarefaction (4.46) or two-shock
// (4.48)–(4.49) (Toro's adaptive choice). Not necessarily positive or finite.
double initial_guess(const Side& l, const Side& r, double gamma) {
  const double du = r.u - l.u;
  const double p_pv =
      std::max(0.0, 0.5 * (l.p + r.p) - 0.125 * du * (l.rho + r.rho) * (l.c + r.c));  // (4.47)
  const double p_min = std::min(l.p, r.p), p_max = std::max(l.p, r.p);
  if (p_max < 2.0 * p_min && p_min <= p_pv && p_pv <= p_max) return p_pv;
  if (p_pv < p_min) {  // (4.46), exact for two rarefactions
    const double z = 0.5 * (gamma - 1.0) / gamma;
    return std::pow((l.c + r.c - 0.5 * (gamma - 1.0) * du) /
                        (l.c / std::pow(l.p, z) + r.c / std::pow(r.p, z)),
                    1.0 / z);
  }
  const double g_l = std::sqrt(l.A / (p_pv + l.B)), g_r = std::sqrt(r.A / (p_pv + r.B));  // (4.49)
  return (g_l * l.p + g_r * r.p - du) / (g_l + g_r);                                     // (4.48)
}

// Root p* > 0 of f(p) = f_L(p) + f_R(p) + Δu (4.5), given f(0) < 0 (no vacuum, (4.40)).
// Newton–Raphson (4.44) on the variable ln p: f is increasing and convex in ln p (each f_K
// is, and f is C¹ at p = p_K), so from any start the first step lands at or right of the
// root and the iterates then fall monotonically onto it. Linear Newton on the concave f(p)
// can undershoot to p < 0 and crawls when γ → 1 makes p* tiny (f ~ p^((γ−1)/2γ)).
// A root below the smallest normal double is returned as that.
double star_pressure(const Side& l, const Side& r, double gamma) {
  constexpr double p_min = std::numeric_limits<double>::min();
  const double du = r.u - l.u;
  // f, its slope in ln p, and its rounding error (a few ulps of the terms it sums).
  struct Value { double f, slope, noise; };
  auto f = [&](double p) {
    const auto fl = pressure_function(p, l, gamma), fr = pressure_function(p, r, gamma);
    const double eps = std::numeric_limits<double>::epsilon();
    return Value{fl.f + fr.f + du, fl.slope + fr.slope,
                 4.0 * eps * (fl.size + fr.size + std::abs(du))};
  };
  // An upper bound hi with f(hi) >= 0 caps the first step. The scale is > 0: with both
  // pressures 0 the gases must collide (Δu < 0).
  const double scale = std::max({l.p, r.p, l.rho * du * du, r.rho * du * du});
  const double guess = initial_guess(l, r, gamma);
  const bool usable = std::isfinite(guess) && guess > 0.0;
  double hi = std::max(scale, usable ? guess : 0.0);
  while (f(hi).f < 0.0) hi *= 2.0;  // f grows like sqrt(p): ends
  double p = usable ? std::clamp(guess, p_min, hi) : hi;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const auto [value, slope, noise] = f(p);
    const double next = std::clamp(p * std::exp(-value / slope), p_min, hi);  // (4.44) in ln p
    const double change = std::abs(next - p) / (0.5 * (next + p));             // CHA (4.45)
    p = next;
    // Also stop once f is down to its rounding error: further steps would only cycle.
    if (change < kTolerance || std::abs(value) <= noise) break;
  }
  return p;
}

// Rarefaction fans (4.56) left and (4.63) right, for head < ξ < tail (so c_K > 0). base = c/c_K
// >= 0 exactly; the clip guards rounding when p* underflowed and u* is not exact.
PrimitiveState left_fan(const PrimitiveState& s, double c, double gamma, double xi) {
  const double base =
      std::max(0.0, 2.0 / (gamma + 1.0) + (gamma - 1.0) / ((gamma + 1.0) * c) * (s.velocity - xi));
  return {s.density * std::pow(base, 2.0 / (gamma - 1.0)),
          2.0 / (gamma + 1.0) * (c + 0.5 * (gamma - 1.0) * s.velocity + xi),
          s.pressure * std::pow(base, 2.0 * gamma / (gamma - 1.0))};
}

PrimitiveState right_fan(const PrimitiveState& s, double c, double gamma, double xi) {
  const double base =
      std::max(0.0, 2.0 / (gamma + 1.0) - (gamma - 1.0) / ((gamma + 1.0) * c) * (s.velocity - xi));
  return {s.density * std::pow(base, 2.0 / (gamma - 1.0)),
          2.0 / (gamma + 1.0) * (-c + 0.5 * (gamma - 1.0) * s.velocity + xi),
          s.pressure * std::pow(base, 2.0 * gamma / (gamma - 1.0))};
}

}  // namespace

RiemannSolution solve_riemann(const PrimitiveState& left, const PrimitiveState& right,
                              double gamma) {
  if (!(gamma > 1.0) || !std::isfinite(gamma)) reject("gamma", gamma, "must be finite and > 1");
  validate(left, "left");
  validate(right, "right");

  RiemannSolution s;
  s.gamma = gamma;
  s.left = left;
  s.right = right;
  s.left_vacuum = left.density == 0.0;
  s.right_vacuum = right.density == 0.0;
  const double c_l = sound_speed(left, gamma), c_r = sound_speed(right, gamma);
  const double g1 = 2.0 / (gamma - 1.0);

  // Vacuum (§4.6): rarefactions into the vacuum, fronts S*L = u_L + 2c_L/(γ−1) and
  // S*R = u_R − 2c_R/(γ−1); a vacuum is generated iff (Δu)_crit <= Δu, i.e. (4.40) fails.
  const bool generated = !s.left_vacuum && !s.right_vacuum &&
                         g1 * (c_l + c_r) <= right.velocity - left.velocity;
  if (s.left_vacuum || s.right_vacuum || generated) {
    s.vacuum_generated = true;
    s.p_star = s.rho_star_left = s.rho_star_right = 0.0;
    if (!s.left_vacuum) {
      s.left_head_speed = left.velocity - c_l;
      s.left_tail_speed = left.velocity + g1 * c_l;  // front S*L
    }
    if (!s.right_vacuum) {
      s.right_head_speed = right.velocity + c_r;
      s.right_tail_speed = right.velocity - g1 * c_r;  // front S*R
    }
    return s;
  }

  const Side l(left, gamma), r(right, gamma);
  const double p = star_pressure(l, r, gamma);
  const double fl = pressure_function(p, l, gamma).f, fr = pressure_function(p, r, gamma).f;
  s.p_star = p;
  s.u_star = 0.5 * (l.u + r.u) + 0.5 * (fr - fl);  // (4.9)
  s.contact_speed = s.u_star;

  const double g6 = (gamma - 1.0) / (gamma + 1.0);
  const double z = 0.5 * (gamma - 1.0) / gamma;
  if (p > l.p) {
    s.left_wave = WaveKind::shock;
    s.rho_star_left = l.rho * (p + g6 * l.p) / (g6 * p + l.p);  // (4.50)
    // (4.51)–(4.52) as S_L = u_L − Q_L/ρ_L with the mass flux Q_L = [(p* + B_L)/A_L]^½,
    // which stays finite for p_L = 0.
    s.left_head_speed = s.left_tail_speed = l.u - std::sqrt((p + l.B) / l.A) / l.rho;
  } else {
    s.left_wave = WaveKind::rarefaction;
    s.rho_star_left = l.rho * std::pow(p / l.p, 1.0 / gamma);  // (4.53)
    s.left_head_speed = l.u - l.c;                             // (4.55)
    s.left_tail_speed = s.u_star - l.c * std::pow(p / l.p, z);  // (4.54), (4.55)
  }
  if (p > r.p) {
    s.right_wave = WaveKind::shock;
    s.rho_star_right = r.rho * (p + g6 * r.p) / (g6 * p + r.p);  // (4.57)
    s.right_head_speed = s.right_tail_speed = r.u + std::sqrt((p + r.B) / r.A) / r.rho;  // (4.58)–(4.59)
  } else {
    s.right_wave = WaveKind::rarefaction;
    s.rho_star_right = r.rho * std::pow(p / r.p, 1.0 / gamma);  // (4.60)
    s.right_head_speed = r.u + r.c;                             // (4.62)
    s.right_tail_speed = s.u_star + r.c * std::pow(p / r.p, z);  // (4.61), (4.62)
  }
  return s;
}

PrimitiveState RiemannSolution::sample(double xi) const {
  if (std::isnan(xi)) return {kNaN, kNaN, kNaN};
  const PrimitiveState vacuum{0.0, 0.0, 0.0};
  // Which wave's side of the contact, or of the vacuum, ξ lies on.
  const bool left_side =
      vacuum_generated ? (!left_vacuum && xi <= left_tail_speed) : xi <= contact_speed;
  const bool right_side =
      vacuum_generated ? (!right_vacuum && xi >= right_tail_speed) : !left_side;
  if (left_side) {
    const PrimitiveState star =
        vacuum_generated ? vacuum : PrimitiveState{rho_star_left, u_star, p_star};
    if (left_wave == WaveKind::shock) return xi <= left_head_speed ? left : star;
    if (xi <= left_head_speed) return left;
    if (xi >= left_tail_speed) return star;
    return left_fan(left, std::sqrt(gamma * left.pressure / left.density), gamma, xi);
  }
  if (right_side) {
    const PrimitiveState star =
        vacuum_generated ? vacuum : PrimitiveState{rho_star_right, u_star, p_star};
    if (right_wave == WaveKind::shock) return xi >= right_head_speed ? right : star;
    if (xi >= right_head_speed) return right;
    if (xi <= right_tail_speed) return star;
    return right_fan(right, std::sqrt(gamma * right.pressure / right.density), gamma, xi);
  }
  return vacuum;
}

L1Errors l1_errors(const RiemannSolution& sol, double x0, double t,
                   std::span<const double> x, std::span<const double> density,
                   std::span<const double> pressure, std::span<const double> velocity,
                   double window_min, double window_max) {
  if (density.size() != x.size() || pressure.size() != x.size() || velocity.size() != x.size())
    throw std::invalid_argument("l1_errors: x, density, pressure and velocity differ in length");
  if (!std::isfinite(t) || t < 0.0)
    throw std::invalid_argument("l1_errors: t = " + std::to_string(t) + " must be finite and >= 0");
  L1Errors e{0.0, 0.0, 0.0, 0};
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(x[i] >= window_min && x[i] <= window_max)) continue;
    const double xi = t > 0.0 ? (x[i] - x0) / t : (x[i] < x0 ? -kInf : kInf);
    const PrimitiveState exact = sol.sample(xi);
    e.density += std::abs(density[i] - exact.density);
    e.pressure += std::abs(pressure[i] - exact.pressure);
    e.velocity += std::abs(velocity[i] - exact.velocity);
    ++e.count;
  }
  const double n = e.count > 0 ? static_cast<double>(e.count) : kNaN;
  e.density /= n;
  e.pressure /= n;
  e.velocity /= n;
  return e;
}

}  // namespace sphark::analysis
