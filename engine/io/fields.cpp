#include "engine/io/fields.hpp"

#include <algorithm>
#include <cmath>

#include "engine/model/stress.hpp"

namespace lpm {

namespace {
// The owners' rows of a part's field through the halo's gather (the field itself serially).
template <class Gather>
Vec gathered(const Simulation& sim, const Vec& local, int width, Gather gather) {
  const Halo* halo = sim.halo();
  if (!halo) return local;
  const std::vector<double> all = gather(*halo, local.data() + halo->owned_begin() * width);
  return Eigen::Map<const Vec>(all.data(), static_cast<Index>(all.size()));
}
}  // namespace

Vec whole_field(const Simulation& sim, const Vec& local, int width) {
  return gathered(sim, local, width, [width](const Halo& h, const double* owned) {
    return h.all_gather(owned, width);
  });
}

Vec root_field(const Simulation& sim, const Vec& local, int width) {
  return gathered(sim, local, width, [width](const Halo& h, const double* owned) {
    return h.gather_on_root(owned, width);
  });
}

Vec part_field(const Simulation& sim, const Vec& whole, int width) {
  const Halo* halo = sim.halo();
  if (!halo) return whole;
  Vec part(halo->local_count() * width);
  for (Index q = 0; q < halo->local_count(); ++q)
    part.segment(q * width, width) = whole.segment(halo->global_index(q) * width, width);
  return part;
}

Index whole_particles(const Simulation& sim) {
  return sim.halo() ? sim.halo()->global_count() : sim.particles();
}

namespace {
std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

const std::vector<std::string>& voigt_names(int dim) {
  static const std::vector<std::string> two{"xx", "yy", "xy"};
  static const std::vector<std::string> three{"xx", "yy", "zz", "yz", "xz", "xy"};
  return dim == 2 ? two : three;
}
}  // namespace

const std::vector<std::string>& field_names() {
  static const std::vector<std::string> names{
      "position", "reference_position", "displacement", "velocity", "force", "damage",
      "stress",   "crack_normal",       "strength",     "Gf"};
  return names;
}

namespace {
// One value per particle, no components.
bool is_scalar(const std::string& name) {
  return name == "damage" || name == "strength" || name == "Gf";
}
}  // namespace

Vec material_values(const Simulation& sim, const std::string& name) {
  const Material& m = sim.body().material();
  const Index N = sim.particles();
  if (const ParticleMaterial* p = sim.particle_material())
    return name == "strength" ? p->strength.matrix() : p->fracture_energy.matrix();
  const auto& value = name == "strength" ? m.strength : m.fracture_energy;
  if (!value) throw Error("the material has no " + name + " (an elastic material)");
  if (m.varies_by_particle()) {  // damage off: the fields still describe the body
    const auto& field = name == "strength" ? m.strength_field : m.fracture_energy_field;
    if (field) return sample(*field, sim.body().lattice(), sim.body().particle_volume()).matrix();
  }
  return Vec::Constant(N, *value);
}

int field_width(const std::string& name, int dim) {
  if (is_scalar(name)) return 1;
  if (name == "stress") return dim == 2 ? 3 : 6;
  if (name == "position" || name == "reference_position" || name == "displacement" ||
      name == "velocity" || name == "force" || name == "crack_normal")
    return dim;
  return 0;
}

namespace {
Vec own_field(Simulation& sim, const std::string& name) {  // this process's particles
  if (name == "position") return sim.position();
  if (name == "reference_position") return sim.body().lattice().reference_position();
  if (name == "displacement") return sim.displacement();
  if (name == "velocity") return sim.velocity();
  if (name == "force") return sim.internal_force();
  if (name == "damage") return sim.damage().matrix();
  if (name == "stress") return sim.stress();
  if (name == "crack_normal") return sim.crack_normal();
  if (name == "strength" || name == "Gf") return material_values(sim, name);
  throw Error("unknown field '" + name + "' (expected " + join(field_names()) + ")");
}
}  // namespace

Vec own_field_values(Simulation& sim, const std::string& name) { return own_field(sim, name); }

Vec field_values(Simulation& sim, const std::string& name) {
  // The whole body's: gathered under mpirun (collective), the field itself serially.
  return whole_field(sim, own_field(sim, name), field_width(name, sim.dim()));
}

std::vector<std::string> component_names(const std::string& name, int dim) {
  if (is_scalar(name)) return {};
  if (name == "stress") {
    std::vector<std::string> c = voigt_names(dim);
    c.push_back("max_principal");
    c.push_back("mises");
    return c;
  }
  std::vector<std::string> c{"x", "y"};
  if (dim == 3) c.push_back("z");
  c.push_back("magnitude");
  return c;
}

std::string default_component(const std::string& name) {
  if (is_scalar(name)) return "";
  if (name == "stress") return "max_principal";
  return "magnitude";
}

Vec part_scalar_field(Simulation& sim, const std::string& name, const std::string& component) {
  const int dim = sim.dim();
  const Index n = sim.particles();  // this process's (all of them serially)
  if (field_width(name, dim) == 0)
    throw Error("unknown field '" + name + "' (expected " + join(field_names()) + ")");
  const auto components = component_names(name, dim);
  if (is_scalar(name)) {
    if (!component.empty()) throw Error(name + " has no components (got '" + component + "')");
    return name == "damage" ? Vec(sim.damage().matrix()) : material_values(sim, name);
  }
  if (std::find(components.begin(), components.end(), component) == components.end())
    throw Error("unknown component '" + component + "' of " + name + " (expected " +
                join(components) + ")");
  Vec out(n);
  if (name == "stress" && component == "max_principal") {
    // (1 - D) sigma_1(sigma0) = sigma_1((1 - D) sigma0), since 1 - D >= 0 (Eq. 4).
    Arr s1(n);
    max_principal(sim.undamaged_stress(), dim, n, s1);
    return ((1.0 - sim.damage()) * s1).matrix();
  }
  const Vec values = own_field(sim, name);
  const int w = field_width(name, dim);
  if (name == "stress" && component == "mises") {
    for (Index p = 0; p < n; ++p) {
      const double* s = &values[p * w];
      if (dim == 2) {  // in-plane components only
        out[p] = std::sqrt(s[0] * s[0] - s[0] * s[1] + s[1] * s[1] + 3 * s[2] * s[2]);
      } else {
        const double a = s[0] - s[1], b = s[1] - s[2], c = s[2] - s[0];
        out[p] = std::sqrt(0.5 * (a * a + b * b + c * c) +
                           3 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]));
      }
    }
    return out;
  }
  if (component == "magnitude") {
    for (Index p = 0; p < n; ++p) out[p] = values.segment(p * w, w).norm();
    return out;
  }
  const int c = static_cast<int>(std::find(components.begin(), components.end(), component) -
                                 components.begin());
  for (Index p = 0; p < n; ++p) out[p] = values[p * w + c];
  return out;
}

Vec scalar_field(Simulation& sim, const std::string& name, const std::string& component) {
  return whole_field(sim, part_scalar_field(sim, name, component), 1);
}

}  // namespace lpm
