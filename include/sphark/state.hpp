// The ODE state: one contiguous N_Vector (DESIGN.md "State"). Blocks, in order:
//   positions (D·n, particle-major: x0 y0 x1 y1 …), velocities (D·n), density (n),
//   specific internal energy (n) of the moving particles,
//   then density (n_wall) and energy (n_wall) of Morris wall particles (their positions live
//   outside the state: they never move).
// StateLayout is the one place that knows the offsets; the Map helpers give zero-copy views.
#pragma once

#include <Eigen/Core>
#include <cstddef>

namespace sphark {

struct StateLayout {
  int dimension = 1;
  std::size_t n = 0;       // moving (gas) particles
  std::size_t n_wall = 0;  // Morris wall particles with evolving ρ, E

  std::size_t size() const { return 2 * dim() * n + 2 * n + 2 * n_wall; }
  std::size_t position() const { return 0; }
  std::size_t velocity() const { return dim() * n; }
  std::size_t density() const { return 2 * dim() * n; }
  std::size_t energy() const { return 2 * dim() * n + n; }
  std::size_t wall_density() const { return 2 * dim() * n + 2 * n; }
  std::size_t wall_energy() const { return 2 * dim() * n + 2 * n + n_wall; }

 private:
  std::size_t dim() const { return static_cast<std::size_t>(dimension); }
};

// Views over raw state memory (an N_Vector's data, or any array of layout.size() doubles).
using VectorMap = Eigen::Map<Eigen::VectorXd>;
using ConstVectorMap = Eigen::Map<const Eigen::VectorXd>;
using PointsMap = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>>;
using ConstPointsMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>>;

template <class Ptr>
auto positions(const StateLayout& l, Ptr y) {
  using M = std::conditional_t<std::is_const_v<std::remove_pointer_t<Ptr>>, ConstPointsMap, PointsMap>;
  return M(y + l.position(), l.dimension, static_cast<Eigen::Index>(l.n));
}
template <class Ptr>
auto velocities(const StateLayout& l, Ptr y) {
  using M = std::conditional_t<std::is_const_v<std::remove_pointer_t<Ptr>>, ConstPointsMap, PointsMap>;
  return M(y + l.velocity(), l.dimension, static_cast<Eigen::Index>(l.n));
}
template <class Ptr>
auto densities(const StateLayout& l, Ptr y) {
  using M = std::conditional_t<std::is_const_v<std::remove_pointer_t<Ptr>>, ConstVectorMap, VectorMap>;
  return M(y + l.density(), static_cast<Eigen::Index>(l.n));
}
template <class Ptr>
auto energies(const StateLayout& l, Ptr y) {
  using M = std::conditional_t<std::is_const_v<std::remove_pointer_t<Ptr>>, ConstVectorMap, VectorMap>;
  return M(y + l.energy(), static_cast<Eigen::Index>(l.n));
}

}  // namespace sphark
