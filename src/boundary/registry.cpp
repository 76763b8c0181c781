// The boundary kinds (include/sphark/boundary/registry.hpp) and the objects of those with
// behaviour (boundary.hpp).
#include "sphark/boundary/registry.hpp"

#include <array>
#include <stdexcept>

#include "boundary.hpp"

namespace sphark {
namespace {

constexpr std::array<BoundaryKindInfo, 7> kinds{{
    {BoundaryKind::free, "free", false, false, false, false, "matter-vacuum boundary: nothing special (SPEC 2.5)"},
    {BoundaryKind::periodic, "periodic", true, true, false, false, "the opposite side continues the domain"},
    {BoundaryKind::monaghan, "monaghan", false, false, true, true,
     "solid wall of Monaghan virtual particles with the repulsive force (25) (SPEC 2.1)"},
    {BoundaryKind::morris, "morris", false, false, true, true,
     "solid wall of Morris particles whose density and energy evolve (SPEC 2.2)"},
    {BoundaryKind::inflow, "inflow", false, false, false, true,
     "particles enter in the [boundary.inflow] state (SPEC 2.3)"},
    {BoundaryKind::outflow, "outflow", false, false, false, true,
     "particles leave, plain or through a buffer zone (SPEC 2.3)"},
    {BoundaryKind::reentry, "reentry", true, true, false, true,
     "inflow equal to outflow: a leaving particle re-enters at the other side with the initial state (SPEC 2.4)"},
}};

}  // namespace

std::span<const BoundaryKindInfo> boundary_kinds() { return kinds; }

const BoundaryKindInfo& boundary_info(BoundaryKind kind) {
  for (const auto& k : kinds)
    if (k.kind == kind) return k;
  throw std::invalid_argument("unknown boundary kind");
}

const BoundaryKindInfo* find_boundary_kind(std::string_view name) {
  for (const auto& k : kinds)
    if (k.name == name) return &k;
  return nullptr;
}

namespace boundary {

std::unique_ptr<Boundary> make_monaghan_wall(std::shared_ptr<const Scene>, int, int);
std::unique_ptr<Boundary> make_morris_wall(std::shared_ptr<const Scene>, int, int);
std::unique_ptr<Boundary> make_inflow(std::shared_ptr<const Scene>, int, int);
std::unique_ptr<Boundary> make_outflow(std::shared_ptr<const Scene>, int, int);
std::unique_ptr<Boundary> make_reentry(std::shared_ptr<const Scene>, int, int);

std::unique_ptr<Boundary> make_boundary(BoundaryKind kind, std::shared_ptr<const Scene> scene, int axis, int side) {
  switch (kind) {
    case BoundaryKind::monaghan: return make_monaghan_wall(std::move(scene), axis, side);
    case BoundaryKind::morris: return make_morris_wall(std::move(scene), axis, side);
    case BoundaryKind::inflow: return make_inflow(std::move(scene), axis, side);
    case BoundaryKind::outflow: return make_outflow(std::move(scene), axis, side);
    case BoundaryKind::reentry: return make_reentry(std::move(scene), axis, side);
    case BoundaryKind::free:
    case BoundaryKind::periodic: return nullptr;
  }
  throw std::invalid_argument("make_boundary: unknown boundary kind");
}

}  // namespace boundary
}  // namespace sphark
