// make_scene_system (setup.hpp): the SPH system of a scene with the particles of its boundaries.
#include <memory>

#include "boundary.hpp"
#include "sphark/boundary/registry.hpp"
#include "sphark/setup.hpp"

namespace sphark {

std::unique_ptr<SphSystem> make_scene_system(const Scene& scene, InitialConditions& ic) {
  auto shared = std::make_shared<const Scene>(scene);
  std::vector<std::unique_ptr<boundary::Boundary>> boundaries;
  for (int a = 0; a < scene.dimension; ++a)
    for (int side = 0; side < 2; ++side)
      if (boundary_info(scene.boundary[a][side]).needs_object)
        boundaries.push_back(boundary::make_boundary(scene.boundary[a][side], shared, a, side));
  if (boundaries.empty()) {
    auto system = make_system(ic.parameters, ic.constants);
    // The viscosity switch's α block (state.hpp), started at α_max: the paper scheme's viscosity
    // until the switch has seen the flow (it decays within ~h/(σ c) where nothing compresses).
    ic.state.resize(system->layout().size(), ic.parameters.viscosity.alpha);
    return system;
  }

  // The gas of the set-up, then each side's particles in axis and side order (ids continue
  // after the gas's).
  const int D = scene.dimension;
  const std::size_t n_gas = ic.constants.mass.size();
  const ConstStateView y0(ic.state.data(), StateLayout{D, n_gas, 0});
  std::vector<boundary::ParticleRecord> halo, state(n_gas);
  for (std::size_t i = 0; i < n_gas; ++i) {
    for (int d = 0; d < D; ++d) {
      state[i].x[d] = y0.x(i, d);
      state[i].u[d] = y0.u(i, d);
    }
    state[i].rho = y0.rho(i);
    state[i].e = y0.e(i);
    state[i].m = ic.constants.mass[i];
    state[i].id = ic.constants.id[i];
  }
  std::int64_t next_id = static_cast<std::int64_t>(n_gas);
  for (std::size_t b = 0; b < boundaries.size(); ++b) {
    boundary::BoundarySetup setup{scene,   ic.parameters, ic.spacing, ic.constants.mass.front(), next_id, halo,
                                  state,   static_cast<int>(b)};
    const std::size_t first = halo.size();
    boundaries[b]->create_particles(setup);
    boundaries[b]->set_halo_range(first, halo.size());
  }

  Halo h;
  std::size_t n_wall = 0;
  for (const auto& p : halo) {
    for (int d = 0; d < D; ++d) {
      h.position.push_back(p.x[d]);
      h.velocity.push_back(p.u[d]);
    }
    h.density.push_back(p.rho);
    h.energy.push_back(p.e);
    h.mass.push_back(p.m);
    h.id.push_back(p.id);
    h.kind.push_back(p.kind);
    n_wall += p.kind == ParticleKind::morris;
  }
  const StateLayout layout{D, state.size(), n_wall};
  ParticleConstants constants;
  std::vector<ParticleKind> kinds;
  std::vector<int> owners;
  ic.state.assign(layout.size(), 0.0);
  StateView y(ic.state.data(), layout);
  for (std::size_t i = 0; i < state.size(); ++i) {
    const auto& p = state[i];
    for (int d = 0; d < D; ++d) {
      y.x(i, d) = p.x[d];
      y.u(i, d) = p.u[d];
    }
    y.rho(i) = p.rho;
    y.e(i) = p.e;
    constants.mass.push_back(p.m);
    constants.id.push_back(p.id);
    kinds.push_back(p.kind);
    owners.push_back(p.owner);
  }
  for (std::size_t k = 0, w = 0; k < halo.size(); ++k)
    if (halo[k].kind == ParticleKind::morris) {
      y.wall_rho(w) = halo[k].rho;
      y.wall_e(w) = halo[k].e;
      ++w;
    }
  ic.constants = constants;
  return std::make_unique<SphSystem>(ic.parameters, std::move(constants), layout, std::move(h), std::move(kinds),
                                     std::move(owners), std::move(boundaries), next_id);
}

}  // namespace sphark
