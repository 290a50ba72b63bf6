// lpm.body{...} and its methods: particles, notches, point sets and boundary conditions.
#include <cmath>

#include "scripting/bindings.hpp"
#include "scripting/distributed.hpp"
#include "scripting/heap.hpp"

namespace lpm::scripting {

namespace {

BodyHandle& check_body(lua_State* L, int arg = 1) {
  return check_handle<BodyHandle>(L, arg, kBody);
}

// Changes after lpm.simulation would silently not reach the simulation (it keeps a copy).
BodyHandle& check_mutable_body(lua_State* L, const char* what) {
  BodyHandle& b = check_body(L);
  if (b.simulations > 0)
    throw lpm::Error(std::string("cannot ") + what +
                     ": this body is already used by a simulation, which keeps its own copy; "
                     "make every change to the body before lpm.simulation");
  return b;
}

int check_axis(lua_State* L, int arg, int dim) {
  if (lua_type(L, arg) != LUA_TSTRING)
    throw ArgError(arg, expected(L, arg, dim == 2 ? "axis 'x' or 'y'" : "axis 'x', 'y' or 'z'"));
  try {
    return axis_from_string(lua_tostring(L, arg), dim);
  } catch (const lpm::Error& e) {
    throw ArgError(arg, e.what());
  }
}

// The whole body's counts after an edit: a band's owned particles, bonds and set members
// summed over the processes (every process makes the same edits). Collective.
void recount(BodyHandle& b) {
  const Lattice& lattice = b.body.lattice();
  b.particles = process_sum(lattice.owned_end() - lattice.owned_begin());
  b.bonds = process_sum(lattice.owned_bond_count());
  b.set_sizes.resize(static_cast<std::size_t>(lattice.set_count()));
  for (SetId id = 0; id < lattice.set_count(); ++id)
    b.set_sizes[id] = process_sum(static_cast<Index>(lattice.set(id).size()));
}

void push_set(lua_State* L, int body_index, int body_id, SetId id) {
  body_index = lua_absindex(L, body_index);
  auto* s = static_cast<SetHandle*>(lua_newuserdatauv(L, sizeof(SetHandle), 1));
  *s = SetHandle{body_id, id};
  luaL_setmetatable(L, kSet);
  lua_pushvalue(L, body_index);
  lua_setiuservalue(L, -2, 1);
}

// ---- lpm.body ----------------------------------------------------------------------------

}  // namespace

int lpm_body(lua_State* L) {
  enter_collective(L, "lpm.body");
  const Options o(L, 1,
                  {"lattice", "spacing", "box", "thickness", "model", "material", "slowest_axis"});
  auto lattice_name = o.opt_string("lattice");
  auto model_name = o.opt_string("model");
  if (lattice_name && *lattice_name != "square" && *lattice_name != "cubic")
    o.fail("lattice", "'square' (2D) or 'cubic' (3D) expected, got '" + *lattice_name + "'");
  Model model = Model::PlaneStress;
  if (model_name) {
    try {
      model = model_from_string(*model_name);
    } catch (const lpm::Error& e) {
      o.fail("model", e.what());
    }
  }
  if (!lattice_name) lattice_name = model == Model::ThreeD ? "cubic" : "square";
  const int dim = *lattice_name == "cubic" ? 3 : 2;
  if (!model_name) model = dim == 3 ? Model::ThreeD : Model::PlaneStress;
  if (dimension(model) != dim)
    o.fail("model", "a " + *lattice_name + " lattice takes " +
                        (dim == 2 ? "'plane_stress' or 'plane_strain'" : "'3d'") + ", got '" +
                        to_string(model) + "'");
  const double spacing = o.number("spacing");
  if (!(std::isfinite(spacing) && spacing > 0))
    o.fail("spacing", "must be > 0, got " + format_number(spacing));
  const std::vector<double> box = o.numbers("box", {static_cast<std::size_t>(2 * dim)});
  double thickness = 1.0;
  if (auto t = o.opt_number("thickness")) {
    // Ignored in 3D (a particle is Dp deep there), so that one table serves the 2D and 3D
    // variants of a case; still checked.
    if (!(std::isfinite(*t) && *t > 0))
      o.fail("thickness", "must be > 0, got " + format_number(*t));
    thickness = *t;
  }
  // The axis numbered slowest: under mpirun the processes' slabs are cut along it.
  int slowest = dim - 1;
  if (auto a = o.opt_string("slowest_axis")) {
    const std::string axes = dim == 2 ? "xy" : "xyz";
    if (a->size() != 1 || axes.find((*a)[0]) == std::string::npos)
      o.fail("slowest_axis", "one of " + std::string(dim == 2 ? "'x', 'y'" : "'x', 'y', 'z'") +
                                 " expected, got '" + *a + "'");
    slowest = static_cast<int>(axes.find((*a)[0]));
  }
  if (o.push("material") == LUA_TNIL) {
    lua_pop(L, 1);
    o.fail("material", "lpm.material expected, got nil");
  }
  const Material material = material_at(L, -1, 1, "material");
  lua_pop(L, 1);

  auto& holder = new_handle<BodyHandle>(L, kBody);
  {  // the set-up's first touches on every thread (heap.hpp)
    const auto cells = Lattice::cells(dim, spacing, box);
    const double count = static_cast<double>(cells[0]) * cells[1] * (dim == 3 ? cells[2] : 1);
    // Not for a lattice beyond the size the Lattice accepts (lattice.cpp): it is refused next.
    if (count < static_cast<double>(Index(1) << 29))
      warm_heap(set_up_bytes(count / process_count(), dim == 2 ? 4 : 9));
  }
  Lattice lattice = make_lattice(dim, spacing, box, slowest);  // mpirun: this process's band
  holder =
      std::make_unique<BodyHandle>(BodyHandle{context(L)->next_id++,
                                              *lattice_name,
                                              Body(std::move(lattice), material, model, thickness),
                                              0,
                                              0,
                                              0,
                                              {}});
  recount(*holder);
  return 1;
}

namespace {

// ---- particles and notches ---------------------------------------------------------------

int body_count(lua_State* L) {
  lua_pushinteger(L, check_body(L).particles);
  return 1;
}

int body_bond_count(lua_State* L) {
  lua_pushinteger(L, static_cast<lua_Integer>(check_body(L).bonds));
  return 1;
}

int body_remove_particles(lua_State* L) {
  enter_collective(L, "body:remove_particles");
  BodyHandle& b = check_mutable_body(L, "remove particles");
  check_function(L, 2);
  Lattice& lattice = b.body.lattice();
  // Under mpirun the predicate sees this process's band, so it may fail on one process
  // only: it is evaluated first, everywhere, and the body changes only when it succeeded
  // on all (as serially, a failed call leaves the body as it was).
  const int dim = lattice.dim();
  const double* X = lattice.reference_position().data();
  std::vector<unsigned char> gone(static_cast<std::size_t>(lattice.count()));
  on_every_process([&] {
    const auto pred = stack_predicate(L, 2, dim);
    for (Index p = 0; p < lattice.count(); ++p) gone[p] = pred(X + p * dim);
  });
  // remove_particles calls its predicate at each particle's position, in order.
  Index removed =
      lattice.remove_particles([&](const double* x) { return gone[(x - X) / dim] != 0; });
  removed = process_sum(removed);
  recount(b);
  lua_pushinteger(L, removed);
  return 1;
}

int body_precrack(lua_State* L) {
  enter_collective(L, "body:precrack");
  BodyHandle& b = check_mutable_body(L, "add a precrack");
  Lattice& lattice = b.body.lattice();
  const int dim = lattice.dim();
  Index cut = 0;
  std::string where;
  if (dim == 2) {
    const Options o(L, 2, {"from", "to"});
    const auto a = o.numbers("from", {2}), c = o.numbers("to", {2});
    if (a == c) o.fail("to", "the notch has zero length (to = from)");
    cut = lattice.cut_bonds({a[0], a[1]}, {c[0], c[1]});
    where = "from (" + format_number(a[0]) + ", " + format_number(a[1]) + ") to (" +
            format_number(c[0]) + ", " + format_number(c[1]) + ")";
  } else {
    const Options o(L, 2, {"from", "to", "through", "span", "p0", "p1", "p2"});
    std::array<double, 3> p0{}, p1{}, p2{};
    if (o.has("p0") || o.has("p1") || o.has("p2")) {
      if (o.has("from") || o.has("to") || o.has("through") || o.has("span"))
        o.fail("p0", "give either {p0=, p1=, p2=} (a rectangle) or {from=, to=} (a swept segment)");
      const auto a = o.numbers("p0", {3}), c = o.numbers("p1", {3}), d = o.numbers("p2", {3});
      p0 = {a[0], a[1], a[2]};
      p1 = {c[0], c[1], c[2]};
      p2 = {d[0], d[1], d[2]};
    } else {
      // The segment from -> to swept along `through` over `span` (default: the whole box).
      const auto a = o.numbers("from", {3}), c = o.numbers("to", {3});
      const int ax = o.axis("through", 3, "z");
      const auto& box = lattice.box();
      std::vector<double> span{box[ax], box[ax + 3]};
      if (o.has("span")) {
        span = o.numbers("span", {2});
        if (!(span[1] > span[0])) o.fail("span", "{min, max} with max > min expected");
      }
      for (int k = 0; k < 3; ++k) p0[k] = p1[k] = p2[k] = a[k];
      for (int k = 0; k < 3; ++k) p1[k] = c[k];
      p0[ax] = p1[ax] = span[0];
      p2[ax] = span[1];
      bool along = true;  // the segment must not run along the sweep
      for (int k = 0; k < 3; ++k)
        if (k != ax && a[k] != c[k]) along = false;
      if (along)
        o.fail("to", "the segment from -> to has no extent across the '" + std::string(1, "xyz"[ax]) +
                         "' direction it is swept along");
    }
    cut = lattice.cut_bonds(p0, p1, p2);
    where = "with corner (" + format_number(p0[0]) + ", " + format_number(p0[1]) + ", " +
            format_number(p0[2]) + ")";
  }
  cut = process_sum(cut);
  b.bonds -= cut;
  if (cut == 0) throw lpm::Error("precrack " + where + " cuts no bond: it misses the body");
  lua_pushinteger(L, cut);
  return 1;
}

int body_point_set(lua_State* L) {
  enter_collective(L, "body:point_set");
  BodyHandle& b = check_mutable_body(L, "add a point set");
  check_function(L, 2);
  Lattice& lattice = b.body.lattice();
  // The owned particles (a band's, under mpirun) for which the predicate holds, found on
  // every process before any adds the set (see remove_particles).
  const int dim = lattice.dim();
  const double* X = lattice.reference_position().data();
  std::vector<Index> members;
  on_every_process([&] {
    const auto pred = stack_predicate(L, 2, dim);
    for (Index p = lattice.owned_begin(); p < lattice.owned_end(); ++p)
      if (pred(X + p * dim)) members.push_back(p);
  });
  const SetId id = lattice.add_set(std::move(members));
  b.set_sizes.push_back(process_sum(static_cast<Index>(lattice.set(id).size())));
  push_set(L, 1, b.id, id);
  return 1;
}

// ---- boundary conditions -----------------------------------------------------------------

SetId check_bc_set(lua_State* L, const BodyHandle& b) {
  const SetId id = check_set(L, 2, b.id);
  if (b.set_sizes[id] == 0)
    throw ArgError(2, "the set is empty (does its predicate return true anywhere?)");
  return id;
}

// The handle of the body's last velocity condition.
void push_velocity_bc(lua_State* L, const BodyHandle& b, SetId set, int axis) {
  auto* h = static_cast<VelocityBCHandle*>(lua_newuserdatauv(L, sizeof(VelocityBCHandle), 0));
  *h = VelocityBCHandle{b.id, static_cast<int>(b.body.velocity_bcs().size()) - 1, axis,
                        b.set_sizes[set]};
  luaL_setmetatable(L, kVelocityBC);
}

int body_velocity_bc(lua_State* L) {
  BodyHandle& b = check_mutable_body(L, "add a velocity condition");
  const SetId set = check_bc_set(L, b);
  const int axis = check_axis(L, 3, b.body.dim());
  b.body.velocity_bc(set, axis, check_time_function(L, 4, "velocity_bc"));
  push_velocity_bc(L, b, set, axis);
  return 1;
}

int body_traction_bc(lua_State* L) {
  BodyHandle& b = check_mutable_body(L, "add a traction condition");
  const SetId set = check_bc_set(L, b);
  const int axis = check_axis(L, 3, b.body.dim());
  b.body.traction_bc(set, axis, check_time_function(L, 4, "traction_bc"));
  return 0;
}

int body_fix(lua_State* L) {
  BodyHandle& b = check_mutable_body(L, "fix particles");
  const SetId set = check_bc_set(L, b);
  if (lua_isnoneornil(L, 3)) {  // every component: one condition (and handle) per axis
    for (int a = 0; a < b.body.dim(); ++a) {
      b.body.fix(set, a);
      push_velocity_bc(L, b, set, a);
    }
    return b.body.dim();
  }
  const int axis = check_axis(L, 3, b.body.dim());
  b.body.fix(set, axis);
  push_velocity_bc(L, b, set, axis);
  return 1;
}

int body_no_damage(lua_State* L) {
  BodyHandle& b = check_mutable_body(L, "mark a no-damage zone");
  b.body.no_damage(check_bc_set(L, b));
  return 0;
}

int velocity_bc_tostring(lua_State* L) {
  const auto* h = static_cast<VelocityBCHandle*>(check_userdata(L, 1, kVelocityBC));
  const std::string s = std::string(kVelocityBC) + " #" + std::to_string(h->index + 1) + ": " +
                        "xyz"[h->axis] + " of " + std::to_string(h->particles) + " particles";
  lua_pushstring(L, s.c_str());
  return 1;
}

// ---- properties --------------------------------------------------------------------------

int body_index(lua_State* L) {
  const BodyHandle& b = check_body(L);
  if (lua_type(L, 2) == LUA_TSTRING) {
    lua_pushvalue(L, 2);
    if (lua_rawget(L, lua_upvalueindex(1)) != LUA_TNIL) return 1;  // a method
    lua_pop(L, 1);
    const std::string key = lua_tostring(L, 2);
    const Body& body = b.body;
    if (key == "dim")
      lua_pushinteger(L, body.dim());
    else if (key == "spacing")
      lua_pushnumber(L, body.spacing());
    else if (key == "thickness")
      lua_pushnumber(L, body.thickness());
    else if (key == "model")
      lua_pushstring(L, to_string(body.model()).c_str());
    else if (key == "lattice")
      lua_pushstring(L, b.lattice.c_str());
    else if (key == "box")
      push_array(L, body.lattice().box().data(), 2 * body.dim());
    else if (key == "slowest_axis")
      lua_pushstring(L, std::string(1, "xyz"[body.lattice().slowest_axis()]).c_str());
    else if (key == "material") {
      auto* m = static_cast<Material*>(lua_newuserdatauv(L, sizeof(Material), 0));
      new (m) Material(body.material());
      luaL_setmetatable(L, kMaterial);
    } else
      lua_pushnil(L);
    return 1;
  }
  lua_pushnil(L);
  return 1;
}

int body_tostring(lua_State* L) {
  const BodyHandle& b = check_body(L);
  const Body& body = b.body;
  const std::string s = std::string(kBody) + ": " + b.lattice + " lattice, " +
                        to_string(body.model()) + ", spacing " + format_short(body.spacing()) +
                        " m, " + std::to_string(b.particles) + " particles" +
                        (b.simulations > 0 ? " (used by a simulation)" : "");
  lua_pushstring(L, s.c_str());
  return 1;
}

// ---- sets --------------------------------------------------------------------------------

const BodyHandle& set_body(lua_State* L, int arg, SetId& id) {
  const auto* s = static_cast<SetHandle*>(check_userdata(L, arg, kSet));
  lua_getiuservalue(L, arg, 1);
  const BodyHandle& b = check_handle<BodyHandle>(L, -1, kBody);
  lua_pop(L, 1);  // the set's user value keeps the body alive
  id = s->id;
  return b;
}

Index set_size(lua_State* L, int arg) {
  SetId id = 0;
  return set_body(L, arg, id).set_sizes[id];
}

int set_count(lua_State* L) {
  lua_pushinteger(L, static_cast<lua_Integer>(set_size(L, 1)));
  return 1;
}

// Under mpirun the members are gathered from every process (collective).
int set_indices(lua_State* L) {
  enter_collective(L, "set:indices");
  SetId id = 0;
  const BodyHandle& b = set_body(L, 1, id);
  const std::vector<Index> members = whole_set(b.body.lattice(), b.body.lattice().set(id));
  ensure_stack(L, 2);
  lua_createtable(L, static_cast<int>(members.size()), 0);
  for (std::size_t i = 0; i < members.size(); ++i) {
    lua_pushinteger(L, members[i] + 1);
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

int set_tostring(lua_State* L) {
  const std::string s = std::string(kSet) + ": " + std::to_string(set_size(L, 1)) + " particles";
  lua_pushstring(L, s.c_str());
  return 1;
}

}  // namespace

SetId check_set(lua_State* L, int arg, int body_id, int set_limit) {
  const auto* s = static_cast<SetHandle*>(check_userdata(L, arg, kSet));
  if (s->body_id != body_id) throw ArgError(arg, "the set belongs to another body");
  if (set_limit >= 0 && s->id >= set_limit)
    throw ArgError(arg, "the set was made after the simulation");
  return s->id;
}

void register_body(lua_State* L) {
  static const luaL_Reg body_methods[] = {
      {"count", guarded<body_count>},
      {"bond_count", guarded<body_bond_count>},
      {"remove_particles", guarded<body_remove_particles>},
      {"precrack", guarded<body_precrack>},
      {"point_set", guarded<body_point_set>},
      {"velocity_bc", guarded<body_velocity_bc>},
      {"traction_bc", guarded<body_traction_bc>},
      {"fix", guarded<body_fix>},
      {"no_damage", guarded<body_no_damage>},
      {nullptr, nullptr},
  };
  new_metatable(L, kBody, body_methods, guarded<handle_gc<BodyHandle>>, guarded<body_tostring>,
                guarded<body_index>);
  static const luaL_Reg set_methods[] = {
      {"count", guarded<set_count>},
      {"indices", guarded<set_indices>},
      {nullptr, nullptr},
  };
  new_metatable(L, kVelocityBC, nullptr, nullptr, guarded<velocity_bc_tostring>);
  new_metatable(L, kSet, set_methods, nullptr, guarded<set_tostring>);
  luaL_getmetatable(L, kSet);
  lua_pushcfunction(L, guarded<set_count>);
  lua_setfield(L, -2, "__len");
  lua_pop(L, 1);
}

}  // namespace lpm::scripting
