// The pair sums of one Rhs evaluation (internal to the library): the traversal that finds
// every pair within the kernel support and adds up the pair terms of
// include/sphark/hydro/pair_terms.hpp. It knows no boundary kinds: it sees particles it
// writes derivatives for (the state's) and read-only ones (the halo: walls), the halo first in
// its index order.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "sphark/hydro/system.hpp"
#include "sphark/neighbours/cell_list.hpp"

namespace sphark::hydro {

// Criteria of (22)–(24) a particle's state bounds (PairInput::limit_mask).
enum LimitCriteria : std::uint8_t { limit_none = 0, limit_force = 1, limit_signal = 2, limit_both = 3 };

struct PairInput {
  // Read-only particles (index 0 … n_halo − 1): D values per particle for position/velocity.
  std::size_t n_halo = 0;
  const double *halo_position = nullptr, *halo_velocity = nullptr, *halo_density = nullptr,
               *halo_energy = nullptr, *halo_mass = nullptr;
  // The state's particles (index n_halo … n_halo + n − 1), in the state's blocks.
  std::size_t n = 0;
  const double *position = nullptr, *velocity = nullptr, *density = nullptr, *energy = nullptr, *mass = nullptr;
  // The viscosity switch's α of the state's particles (modern scheme; null: viscosity.alpha).
  const double* alpha = nullptr;
  // Per index (halo first): which of (23) and (24) the particle's state bounds; null: all, both.
  const std::uint8_t* limit_mask = nullptr;
  // A domain-decomposed run (src/parallel/domain.hpp): the cell grid is that of all ranks'
  // particles — their bounding box [extent_lo, extent_hi] and count — not of these (CellList::
  // set_extent), so that every sum runs in the serial run's order.
  bool global_extent = false;
  std::array<double, 3> extent_lo{}, extent_hi{};
  std::size_t extent_n = 0;
  // Per index (halo first), the particle's index in the serial run's sums (CellList::build's
  // key): a decomposed run's halo block holds other ranks' particles. Null: the index itself.
  const std::int64_t* order_key = nullptr;
};

// The grid extent a PairInput asks for (null: that of its particles).
template <int D>
inline const typename CellList<D>::Extent* input_extent(const PairInput& in, typename CellList<D>::Extent& e) {
  if (!in.global_extent) return nullptr;
  for (int d = 0; d < D; ++d) {
    e.lo[d] = in.extent_lo[d];
    e.hi[d] = in.extent_hi[d];
  }
  e.n = in.extent_n;
  return &e;
}

struct PairOutput {
  // Derivatives of the state's particles, in the state's blocks: dr/dt = u, du/dt (9) with the
  // external forces, dρ/dt (7), dE/dt (8).
  double *dposition = nullptr, *dvelocity = nullptr, *ddensity = nullptr, *denergy = nullptr;
  // dα/dt of the viscosity switch (modern scheme with sph.viscosity_switch; else null).
  double* dalpha = nullptr;
  // dρ/dt and dE/dt of the halo particles (null: not wanted).
  double *halo_ddensity = nullptr, *halo_denergy = nullptr;
  StepLimits limits;  // (23)–(24) over the particles the mask selects
};

class PairLoop {
 public:
  virtual ~PairLoop() = default;
  virtual void evaluate(const PairInput& in, PairOutput& out, int threads) = 0;
  RhsTimings timings;  // build, pair loop and scatter seconds (total is the caller's)
};

// The compiled specialisation for these parameters: the kernel, the dimension, the features
// (viscosity, a wrapping axis) and the instruction set: AVX-512 (F, VL, DQ) when the CPU has it,
// else AVX2 + FMA when it has them, else the portable build; SPHARK_KERNEL=baseline, avx2 or
// avx512 in the environment asks for one (an instruction set the CPU lacks is an error).
std::unique_ptr<PairLoop> make_pair_loop(const PhysicsParameters& params);

// The pair loop of one kernel, compiled for one instruction set (pair_traversal.hpp; explicitly
// instantiated for each kernel in pair_loop_KERNEL.cpp, pair_loop_KERNEL_avx2.cpp and
// pair_loop_KERNEL_avx512.cpp).
// The modern scheme's pair sums likewise: make_modern<Kernel> (modern_traversal.hpp;
// modern_loop_KERNEL.cpp, modern_loop_KERNEL_avx2.cpp and modern_loop_KERNEL_avx512.cpp).
namespace baseline {
template <template <int> class Kernel>
std::unique_ptr<PairLoop> make(const PhysicsParameters& params);
template <template <int> class Kernel>
std::unique_ptr<PairLoop> make_modern(const PhysicsParameters& params);
}
namespace avx2 {
template <template <int> class Kernel>
std::unique_ptr<PairLoop> make(const PhysicsParameters& params);
template <template <int> class Kernel>
std::unique_ptr<PairLoop> make_modern(const PhysicsParameters& params);
}
namespace avx512 {
template <template <int> class Kernel>
std::unique_ptr<PairLoop> make(const PhysicsParameters& params);
template <template <int> class Kernel>
std::unique_ptr<PairLoop> make_modern(const PhysicsParameters& params);
}

}  // namespace sphark::hydro
