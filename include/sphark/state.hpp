// The ODE state: one contiguous array of doubles (an N_Vector's data; DESIGN.md "State").
// Blocks, in order:
//   positions   D·n   particle-major: x0 y0 x1 y1 …
//   velocities  D·n
//   density     n
//   energy      n     specific internal energy E
//   wall density  n_wall   of the Morris wall particles (their ρ and E evolve by (7)–(8);
//   wall energy   n_wall   their positions never change and live outside the state)
//   alpha         n_alpha  the viscosity switch's α_i of the moving particles (sph.viscosity_switch:
//                          n_alpha = n; else 0, and the state is the paper scheme's)
// n counts the particles that move (gas, and the inflow and outflow-buffer particles of flow
// boundaries). StateLayout is the only code that knows these offsets; everything else reads
// and writes the state through a StateView.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <span>
#include <type_traits>

namespace sphark {

struct StateLayout {
  int dimension = 1;
  std::size_t n = 0;       // moving particles
  std::size_t n_wall = 0;  // Morris wall particles (ρ, E only)
  std::size_t n_alpha = 0;  // 0, or n with the viscosity switch

  std::size_t size() const { return 2 * dim() * n + 2 * n + 2 * n_wall + n_alpha; }
  std::size_t position() const { return 0; }
  std::size_t velocity() const { return dim() * n; }
  std::size_t density() const { return 2 * dim() * n; }
  std::size_t energy() const { return 2 * dim() * n + n; }
  std::size_t wall_density() const { return 2 * dim() * n + 2 * n; }
  std::size_t wall_energy() const { return 2 * dim() * n + 2 * n + n_wall; }
  std::size_t alpha() const { return 2 * dim() * n + 2 * n + 2 * n_wall; }

  bool operator==(const StateLayout&) const = default;

 private:
  std::size_t dim() const { return static_cast<std::size_t>(dimension); }
};

// A view of one state (T = double to write, const double to read): field accessors by particle
// and whole blocks as spans or Eigen maps (zero copies).
template <class T>
class BasicStateView {
  static_assert(std::is_same_v<std::remove_const_t<T>, double>);
  using Points = std::conditional_t<std::is_const_v<T>, Eigen::Map<const Eigen::MatrixXd>, Eigen::Map<Eigen::MatrixXd>>;
  using Values = std::conditional_t<std::is_const_v<T>, Eigen::Map<const Eigen::VectorXd>, Eigen::Map<Eigen::VectorXd>>;

 public:
  BasicStateView(T* y, const StateLayout& l) : y_(y), l_(l) {}
  template <class U>
    requires(std::is_const_v<T> && !std::is_const_v<U>)
  BasicStateView(const BasicStateView<U>& v) : y_(v.data()), l_(v.layout()) {}

  const StateLayout& layout() const { return l_; }
  int dimension() const { return l_.dimension; }
  std::size_t count() const { return l_.n; }
  std::size_t wall_count() const { return l_.n_wall; }
  T* data() const { return y_; }

  // Particle i (0 ≤ i < count()): component d of its position and velocity, its ρ and E.
  T& x(std::size_t i, int d) const { return y_[l_.position() + i * D() + d]; }
  T& u(std::size_t i, int d) const { return y_[l_.velocity() + i * D() + d]; }
  T& rho(std::size_t i) const { return y_[l_.density() + i]; }
  T& e(std::size_t i) const { return y_[l_.energy() + i]; }
  // Its D position / velocity components in a row.
  T* position(std::size_t i) const { return y_ + l_.position() + i * D(); }
  T* velocity(std::size_t i) const { return y_ + l_.velocity() + i * D(); }
  // Morris wall particle k (0 ≤ k < wall_count()).
  T& wall_rho(std::size_t k) const { return y_[l_.wall_density() + k]; }
  T& wall_e(std::size_t k) const { return y_[l_.wall_energy() + k]; }
  // The switch's α of particle i (0 ≤ i < alpha_count(): with the viscosity switch only).
  std::size_t alpha_count() const { return l_.n_alpha; }
  T& alpha(std::size_t i) const { return y_[l_.alpha() + i]; }

  // Whole blocks.
  std::span<T> positions() const { return {y_ + l_.position(), D() * l_.n}; }
  std::span<T> velocities() const { return {y_ + l_.velocity(), D() * l_.n}; }
  std::span<T> densities() const { return {y_ + l_.density(), l_.n}; }
  std::span<T> energies() const { return {y_ + l_.energy(), l_.n}; }
  std::span<T> wall_densities() const { return {y_ + l_.wall_density(), l_.n_wall}; }
  std::span<T> wall_energies() const { return {y_ + l_.wall_energy(), l_.n_wall}; }
  std::span<T> alphas() const { return {y_ + l_.alpha(), l_.n_alpha}; }
  std::span<T> all() const { return {y_, l_.size()}; }
  // Positions and velocities as D × n matrices (column i: particle i), ρ and E as vectors.
  Points position_matrix() const { return Points(y_ + l_.position(), l_.dimension, static_cast<Eigen::Index>(l_.n)); }
  Points velocity_matrix() const { return Points(y_ + l_.velocity(), l_.dimension, static_cast<Eigen::Index>(l_.n)); }
  Values density_vector() const { return Values(y_ + l_.density(), static_cast<Eigen::Index>(l_.n)); }
  Values energy_vector() const { return Values(y_ + l_.energy(), static_cast<Eigen::Index>(l_.n)); }

 private:
  std::size_t D() const { return static_cast<std::size_t>(l_.dimension); }
  T* y_;
  StateLayout l_;
};

using StateView = BasicStateView<double>;
using ConstStateView = BasicStateView<const double>;

}  // namespace sphark
