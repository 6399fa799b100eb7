#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <lua.hpp>
#include <set>
#include <sstream>
#include <string_view>

#include "engine/mesh/import.hpp"
#include "engine/registry.hpp"
#include "engine/step/fabrics.hpp"
#include "scripting/scene.hpp"
#include "scripting/source_map.hpp"

namespace taut {

namespace {

// Raw reads only: a scene table's metamethods (__index, __len) would otherwise run outside any
// protected call, where a Lua error cannot be caught.
int rawfield(lua_State* L, int idx, const char* key) {
  idx = lua_absindex(L, idx);
  lua_pushstring(L, key);
  return lua_rawget(L, idx);
}

lua_Integer rawlen(lua_State* L, int idx) { return lua_Integer(lua_rawlen(L, idx)); }

// Reads values off the Lua stack, naming file:line and the key path in every error.
class Reader {
 public:
  // `map` null: values come from a call into the script (no source lines); `context` names it
  Reader(lua_State* L, std::string file, const SourceMap* map, std::string context = {})
      : L(L), file_(std::move(file)), map_(map), context_(std::move(context)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    const std::string where = map_ ? file_ + ":" + std::to_string(map_->line(path)) : file_ + ": " + context_;
    lua_settop(L, 0);
    throw SceneError(where + ": " + path + ": " + message);
  }

  std::string describe(int idx) const {
    switch (lua_type(L, idx)) {
      case LUA_TNIL:
        return "nothing";
      case LUA_TNUMBER: {
        std::ostringstream s;
        s << lua_tonumber(L, idx);
        return s.str();
      }
      case LUA_TSTRING:
        return "'" + std::string(lua_tostring(L, idx)) + "'";
      case LUA_TBOOLEAN:
        return lua_toboolean(L, idx) ? "true" : "false";
      default:
        return std::string("a ") + luaL_typename(L, idx);
    }
  }

  [[noreturn]] void expected(const std::string& path, const std::string& what, int idx) const {
    fail(path, "expected " + what + ", got " + describe(idx));
  }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  static std::string at(const std::string& path, int i) { return path + "[" + std::to_string(i) + "]"; }

  // Every key of the record at `idx` must be one of `allowed`.
  void keys(int idx, const std::string& path, std::initializer_list<const char*> allowed) const {
    idx = lua_absindex(L, idx);
    lua_pushnil(L);
    while (lua_next(L, idx)) {
      lua_pop(L, 1);
      if (lua_type(L, -1) != LUA_TSTRING) {
        lua_pop(L, 1);
        fail(path, "unexpected list entry in a record (expected named keys)");
      }
      const std::string k = lua_tostring(L, -1);
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; })) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        lua_pop(L, 1);
        fail(join(path, k), "unknown key (expected one of: " + list + ")");
      }
    }
  }

  // Pushes t[key] (t at idx); returns false (and pushes nothing) when absent.
  bool field(int idx, const char* key) const {
    if (rawfield(L, idx, key) == LUA_TNIL) {
      lua_pop(L, 1);
      return false;
    }
    return true;
  }

  double number_value(int idx, const std::string& path, const std::string& what = "a number") const {
    if (lua_type(L, idx) != LUA_TNUMBER) expected(path, what, idx);
    const double v = lua_tonumber(L, idx);
    if (!std::isfinite(v)) expected(path, "a finite number", idx);
    return v;
  }

  // Optional number with a check; `what` describes the accepted range and unit.
  template <typename Ok>
  void number(int t, const char* key, const std::string& path, double& out, Ok ok, const std::string& what) const {
    if (!field(t, key)) return;
    const std::string p = join(path, key);
    const double v = number_value(-1, p, what);
    if (!ok(v)) expected(p, what, -1);
    out = v;
    lua_pop(L, 1);
  }

  template <typename Ok>
  void integer(int t, const char* key, const std::string& path, int& out, Ok ok, const std::string& what) const {
    if (!field(t, key)) return;
    const std::string p = join(path, key);
    if (!lua_isinteger(L, -1) &&
        !(lua_type(L, -1) == LUA_TNUMBER && std::floor(lua_tonumber(L, -1)) == lua_tonumber(L, -1)))
      expected(p, what, -1);
    const double v = lua_tonumber(L, -1);
    if (v < -1e9 || v > 1e9 || !ok(int(v))) expected(p, what, -1);
    out = int(v);
    lua_pop(L, 1);
  }

  void boolean(int t, const char* key, const std::string& path, bool& out) const {
    if (!field(t, key)) return;
    if (!lua_isboolean(L, -1)) expected(join(path, key), "true or false", -1);
    out = lua_toboolean(L, -1);
    lua_pop(L, 1);
  }

  bool string(int t, const char* key, const std::string& path, std::string& out) const {
    if (!field(t, key)) return false;
    if (lua_type(L, -1) != LUA_TSTRING) expected(join(path, key), "a string", -1);
    out = lua_tostring(L, -1);
    lua_pop(L, 1);
    return true;
  }

  // A list of exactly N numbers at the stack top.
  template <int N>
  std::array<double, N> numbers(const std::string& path, const std::string& what) const {
    if (!lua_istable(L, -1) || rawlen(L, -1) != N) expected(path, what, -1);
    std::array<double, N> a{};
    for (int i = 0; i < N; ++i) {
      lua_rawgeti(L, -1, i + 1);
      a[i] = number_value(-1, at(path, i + 1), what);
      lua_pop(L, 1);
    }
    return a;
  }

  bool vec3(int t, const char* key, const std::string& path, Vec3& out,
            const std::string& what = "a list of three numbers {x, y, z}") const {
    if (!field(t, key)) return false;
    const auto a = numbers<3>(join(path, key), what);
    out = Vec3(a[0], a[1], a[2]);
    lua_pop(L, 1);
    return true;
  }

  lua_State* L;

 private:
  std::string file_;
  const SourceMap* map_;
  std::string context_;
};

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error(path + ": is a directory, expected a scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open scene file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every key of a material table, checked as it is read so that each error names its line.
void read_material(const Reader& r, const std::string& path, MaterialDef& m) {
  lua_State* L = r.L;
  if (!lua_istable(L, -1)) r.expected(path, "a material table", -1);
  r.keys(-1, path,
         {"kind", "preset", "density", "stretch", "shear", "bend", "young", "poisson", "damping", "strain_limits",
          "strain_limiting"});
  // a preset gives a cloth's density, stretch, shear and bend; the table's own keys override them
  if (r.string(-1, "preset", path, m.preset)) {
    const MeasuredFabric* f = find_fabric(m.preset);
    if (!f) {
      rawfield(L, -1, "preset");
      r.expected(Reader::join(path, "preset"), "one of " + fabric_names(), -1);
    }
    m.kind = MaterialKind::Cloth;
    m.cloth = fit_fabric(*f).cloth;
  }
  std::string kind = m.preset.empty() ? "" : "cloth";
  if (!r.string(-1, "kind", path, kind) && kind.empty())
    r.fail(path, "missing key 'kind' (expected \"cloth\" or \"solid\", or a cloth 'preset')");
  if (!m.preset.empty() && kind != "cloth") {
    rawfield(L, -1, "kind");
    r.expected(Reader::join(path, "kind"), "\"cloth\" (a preset is a cloth)", -1);
  }
  if (kind == "cloth")
    m.kind = MaterialKind::Cloth;
  else if (kind == "solid")
    m.kind = MaterialKind::Solid;
  else {
    rawfield(L, -1, "kind");
    r.expected(Reader::join(path, "kind"), "\"cloth\" or \"solid\"", -1);
  }
  auto positive = [](double v) { return v > 0; };
  auto nonneg = [](double v) { return v >= 0; };
  if (m.kind == MaterialKind::Cloth) {
    for (const char* k : {"young", "poisson"})
      if (r.field(-1, k)) r.fail(Reader::join(path, k), "not a cloth parameter (cloth takes stretch, shear, bend)");
    r.number(-1, "density", path, m.cloth.density, positive, "a number > 0 (kg/m^2)");
    r.number(-1, "stretch", path, m.cloth.stretch, nonneg, "a number >= 0 (N/m)");
    r.number(-1, "shear", path, m.cloth.shear, nonneg, "a number >= 0 (N/m)");
    r.number(-1, "bend", path, m.cloth.bend, nonneg, "a number >= 0 (N m)");
  } else {
    for (const char* k : {"stretch", "shear", "bend"})
      if (r.field(-1, k)) r.fail(Reader::join(path, k), "not a solid parameter (solids take young, poisson)");
    r.number(-1, "density", path, m.solid.density, positive, "a number > 0 (kg/m^3)");
    r.number(-1, "young", path, m.solid.young, positive, "a number > 0 (Pa)");
    r.number(
        -1, "poisson", path, m.solid.poisson, [](double v) { return v >= 0 && v < 0.5; }, "a number in [0, 0.5)");
  }
  if (r.field(-1, "damping")) {
    const std::string p = Reader::join(path, "damping");
    if (!lua_istable(L, -1)) r.expected(p, "a table {mass = 1/s, stiffness = s}", -1);
    r.keys(-1, p, {"mass", "stiffness"});
    r.number(-1, "mass", p, m.damping.mass, nonneg, "a number >= 0 (1/s)");
    r.number(-1, "stiffness", p, m.damping.stiffness, nonneg, "a number >= 0 (s)");
    lua_pop(L, 1);
  }
  if (r.field(-1, "strain_limits")) {
    const std::string p = Reader::join(path, "strain_limits");
    bool named = false;  // the record form {warp = ..., weft = ..., shear = ...}
    if (lua_istable(L, -1))
      for (const char* k : {"warp", "weft", "shear", "warp_direction"})
        if (r.field(-1, k)) {
          lua_pop(L, 1);
          named = true;
        }
    if (named) {
      if (m.kind != MaterialKind::Cloth) r.fail(p, "anisotropic limits (warp, weft, shear) are for cloth");
      r.keys(-1, p, {"warp", "weft", "shear", "warp_direction"});
      AnisotropicLimits a;
      for (auto [key, lim] : {std::pair{"warp", &a.warp}, std::pair{"weft", &a.weft}}) {
        const std::string what = "{lo, hi} with 0 < lo <= 1 <= hi (the thread's stretch)";
        if (!r.field(-1, key)) r.fail(p, std::string("missing key '") + key + "' (" + what + ")");
        *lim = r.numbers<2>(Reader::join(p, key), what);
        if (!((*lim)[0] > 0 && (*lim)[0] <= 1 && (*lim)[1] >= 1)) r.expected(Reader::join(p, key), what, -1);
        lua_pop(L, 1);
      }
      const std::string shear_what =
          "a number >= 0 below the warp and weft lower limits (|a^T S b|: sin of half the shear angle)";
      a.shear = -1;
      r.number(
          -1, "shear", p, a.shear, [&](double v) { return v >= 0 && v < std::min(a.warp[0], a.weft[0]); }, shear_what);
      if (a.shear < 0) r.fail(p, "missing key 'shear' (" + shear_what + ")");
      const std::string dir_what = "a nonzero list of three numbers {x, y, z}";
      if (r.vec3(-1, "warp_direction", p, a.warp_direction, dir_what) && !(a.warp_direction.norm() > 0)) {
        rawfield(L, -1, "warp_direction");
        r.expected(Reader::join(p, "warp_direction"), dir_what, -1);
      }
      m.anisotropic = a;
      m.strain_limits = anisotropic_envelope(a);
      lua_pop(L, 1);
    } else {
      const std::string what =
          "{s_min, s_max} with 0 < s_min <= 1 <= s_max, or {warp = {lo, hi}, weft = {lo, hi}, shear = s}";
      const auto a = r.numbers<2>(p, what);
      if (!(a[0] > 0 && a[0] <= 1 && a[1] >= 1)) r.expected(p, what, -1);
      m.strain_limits = {a[0], a[1]};
      lua_pop(L, 1);
    }
  }
  if (r.field(-1, "strain_limiting")) {
    const std::string p = Reader::join(path, "strain_limiting");
    auto alternatives = [](const std::vector<std::string>& names) {
      std::string out;
      for (const auto& n : names) out += (out.empty() ? "\"" : " | \"") + n + "\"";
      return out;
    };
    const std::string what = "false, or a table {solver = " + alternatives(solver_names()) +
                             ", mode = " + alternatives(strain_mode_names()) + ", ...}";
    if (lua_isboolean(L, -1)) {
      m.limiting.enabled = lua_toboolean(L, -1);
    } else {
      if (!lua_istable(L, -1)) r.expected(p, what, -1);
      r.keys(-1, p,
             {"solver", "mode", "metric", "aux_mass", "tolerance", "max_iterations", "max_rounds", "round_tolerance"});
      if (r.string(-1, "solver", p, m.limiting.solver) && !find_strain_solver(m.limiting.solver)) {
        rawfield(L, -1, "solver");
        r.expected(Reader::join(p, "solver"), quoted_names(solver_names()), -1);
      }
      std::string mode;
      if (r.string(-1, "mode", p, mode)) {
        if (const StrainModeEntry* e = find_strain_mode(mode)) {
          m.limiting.mode = e->mode;
        } else {
          rawfield(L, -1, "mode");
          r.expected(Reader::join(p, "mode"), quoted_names(strain_mode_names()), -1);
        }
      }
      std::string metric;
      if (r.string(-1, "metric", p, metric)) {
        if (metric == "incremental" || metric == "mass") {
          m.limiting.incremental_metric = metric == "incremental";
        } else {
          rawfield(L, -1, "metric");
          r.expected(Reader::join(p, "metric"), "\"incremental\" or \"mass\"", -1);
        }
      }
      r.number(-1, "aux_mass", p, m.limiting.aux_mass, positive, "a number > 0 (fraction of the triangle's mass / 3)");
      r.number(
          -1, "tolerance", p, m.limiting.tolerance, [](double v) { return v > 0 && v < 1; }, "a number in (0, 1)");
      r.integer(
          -1, "max_iterations", p, m.limiting.max_iterations, [](int v) { return v >= 1; }, "an integer >= 1");
      r.integer(
          -1, "max_rounds", p, m.limiting.max_rounds, [](int v) { return v >= 1; }, "an integer >= 1");
      r.number(
          -1, "round_tolerance", p, m.limiting.round_tolerance, [](double v) { return v >= 0 && v < 1; },
          "a number in [0, 1)");
    }
    lua_pop(L, 1);
  }
  if (const StrainSolverEntry* e = find_strain_solver(m.limiting.solver); m.anisotropic && e && !e->anisotropic)
    r.fail(Reader::join(path, "strain_limiting.solver"),
           "anisotropic strain_limits need solver ipm or sdpa, not '" + m.limiting.solver + "'");
}

// The keys `file`, `scale` and `translate` of the table at the stack top (at `path`); the file is
// imported here so that its errors name the scene line. `dir`: the scene file's directory, against
// which a relative `file` is resolved.
void read_file_mesh(const Reader& r, const std::string& path, const std::filesystem::path& dir, FileMeshDef& d) {
  const std::string p = Reader::join(path, "file");
  std::string name;
  if (!r.string(-1, "file", path, name)) r.fail(path, "missing key 'file' (a mesh file name)");
  if (name.empty()) r.fail(p, "expected a mesh file name, got ''");
  const std::filesystem::path fp(name);
  d.path = (fp.is_absolute() ? fp : dir / fp).lexically_normal().string();
  r.number(
      -1, "scale", path, d.scale, [](double v) { return v > 0; }, "a number > 0");
  r.vec3(-1, "translate", path, d.translate, "a list of three numbers {x, y, z} (m)");
  try {
    load_file_mesh(d);
  } catch (const MeshImportError& e) {
    r.fail(p, e.what());
  }
}

// Every key of a mesh table (grid, box or file, and its placement), checked as it is read.
void read_mesh(const Reader& r, const std::string& path, const std::filesystem::path& dir, SimDef& sim, MeshDef& m) {
  lua_State* L = r.L;
  if (!lua_istable(L, -1)) r.expected(path, "a mesh table", -1);
  r.keys(-1, path, {"name", "grid", "box", "file", "scale", "translate", "material"});
  if (!r.string(-1, "name", path, m.name)) r.fail(path, "missing key 'name'");
  std::string mat;
  if (!r.string(-1, "material", path, mat)) r.fail(path, "missing key 'material'");
  auto it =
      std::find_if(sim.materials.begin(), sim.materials.end(), [&](const MaterialDef& d) { return d.name == mat; });
  if (it == sim.materials.end()) {
    // not the scene's own: a preset named directly, used as it is
    if (const MeasuredFabric* f = find_fabric(mat)) {
      MaterialDef d;
      d.name = mat;
      d.preset = mat;
      d.cloth = fit_fabric(*f).cloth;
      sim.materials.push_back(d);
      it = sim.materials.end() - 1;
    } else {
      rawfield(L, -1, "material");
      r.expected(Reader::join(path, "material"),
                 "the name of a material in 'materials' or of a preset (" + fabric_names() + ")", -1);
    }
  }
  m.material = int(it - sim.materials.begin());
  const bool grid = r.field(-1, "grid");
  if (grid) lua_pop(L, 1);
  const bool box = r.field(-1, "box");
  if (box) lua_pop(L, 1);
  const bool file = r.field(-1, "file");
  if (file) lua_pop(L, 1);
  if (int(grid) + int(box) + int(file) != 1)
    r.fail(path, "expected exactly one of 'grid' (cloth), 'box' (solid) or 'file' (cloth from a mesh file)");
  if (!file)
    for (const char* k : {"scale", "translate"})
      if (r.field(-1, k)) r.fail(Reader::join(path, k), "only a 'file' mesh takes scale and translate");
  const MaterialKind kind = it->kind;
  if (file) {
    const std::string p = Reader::join(path, "file");
    if (kind != MaterialKind::Cloth)
      r.fail(p, "a file mesh is cloth (tetrahedral import is not supported): its material must have kind = \"cloth\"");
    m.source = MeshSource::File;
    read_file_mesh(r, path, dir, m.file);
  } else if (grid) {
    const std::string p = Reader::join(path, "grid");
    if (kind != MaterialKind::Cloth) r.fail(p, "a grid is cloth: its material must have kind = \"cloth\"");
    m.source = MeshSource::Grid;
    rawfield(L, -1, "grid");
    if (!lua_istable(L, -1)) r.expected(p, "a table", -1);
    r.keys(-1, p, {"size", "resolution", "center", "plane"});
    if (r.field(-1, "size")) {
      const std::string what = "two numbers > 0 {width, height} (m)";
      const auto a = r.numbers<2>(Reader::join(p, "size"), what);
      if (!(a[0] > 0 && a[1] > 0)) r.expected(Reader::join(p, "size"), what, -1);
      m.grid.size = Vec2(a[0], a[1]);
      lua_pop(L, 1);
    }
    if (r.field(-1, "resolution")) {
      const std::string what = "two integers in [1, 1000] {cells along width, cells along height}";
      const auto a = r.numbers<2>(Reader::join(p, "resolution"), what);
      for (double v : a)
        if (!(v >= 1 && v <= 1000 && std::floor(v) == v)) r.expected(Reader::join(p, "resolution"), what, -1);
      m.grid.resolution = {int(a[0]), int(a[1])};
      lua_pop(L, 1);
    }
    r.vec3(-1, "center", p, m.grid.center);
    std::string plane;
    if (r.string(-1, "plane", p, plane)) {
      if (plane == "xy")
        m.grid.plane = Plane::XY;
      else if (plane == "xz")
        m.grid.plane = Plane::XZ;
      else if (plane == "yz")
        m.grid.plane = Plane::YZ;
      else {
        rawfield(L, -1, "plane");
        r.expected(Reader::join(p, "plane"), "\"xy\", \"xz\" or \"yz\"", -1);
      }
    }
    lua_pop(L, 1);
  } else {
    const std::string p = Reader::join(path, "box");
    if (kind != MaterialKind::Solid) r.fail(p, "a box is a solid: its material must have kind = \"solid\"");
    m.source = MeshSource::Box;
    rawfield(L, -1, "box");
    if (!lua_istable(L, -1)) r.expected(p, "a table", -1);
    r.keys(-1, p, {"size", "resolution", "center"});
    if (r.field(-1, "size")) {
      const std::string what = "three numbers > 0 {x, y, z} (m)";
      const auto a = r.numbers<3>(Reader::join(p, "size"), what);
      if (!(a[0] > 0 && a[1] > 0 && a[2] > 0)) r.expected(Reader::join(p, "size"), what, -1);
      m.box.size = Vec3(a[0], a[1], a[2]);
      lua_pop(L, 1);
    }
    if (r.field(-1, "resolution")) {
      const std::string what = "three integers in [1, 200] {cells along x, y, z}";
      const auto a = r.numbers<3>(Reader::join(p, "resolution"), what);
      for (double v : a)
        if (!(v >= 1 && v <= 200 && std::floor(v) == v)) r.expected(Reader::join(p, "resolution"), what, -1);
      m.box.resolution = {int(a[0]), int(a[1]), int(a[2])};
      lua_pop(L, 1);
    }
    r.vec3(-1, "center", p, m.box.center);
    lua_pop(L, 1);
  }
}

void read_pin(Reader& r, LuaSandbox& lua, const std::string& path, const SimDef& sim, PinDef& pin) {
  lua_State* L = r.L;
  if (!lua_istable(L, -1)) r.expected(path, "a pin table", -1);
  r.keys(-1, path, {"name", "mesh", "vertices", "where"});
  if (!r.string(-1, "name", path, pin.name)) r.fail(path, "missing key 'name'");
  std::string mesh;
  if (!r.string(-1, "mesh", path, mesh)) r.fail(path, "missing key 'mesh'");
  auto it = std::find_if(sim.meshes.begin(), sim.meshes.end(), [&](const MeshDef& d) { return d.name == mesh; });
  if (it == sim.meshes.end()) {
    rawfield(L, -1, "mesh");
    r.expected(Reader::join(path, "mesh"), "the name of a mesh in 'meshes'", -1);
  }
  pin.mesh = int(it - sim.meshes.begin());
  const int count = mesh_vertex_count(*it);
  std::set<int> chosen;
  if (r.field(-1, "vertices")) {
    const std::string p = Reader::join(path, "vertices");
    if (!lua_istable(L, -1)) r.expected(p, "a list of vertex indices (from 0)", -1);
    const lua_Integer n = rawlen(L, -1);
    for (lua_Integer i = 1; i <= n; ++i) {
      lua_rawgeti(L, -1, i);
      const std::string what = "a vertex index in [0, " + std::to_string(count - 1) + "] of mesh '" + mesh + "'";
      if (!lua_isinteger(L, -1)) r.expected(Reader::at(p, int(i)), what, -1);
      const lua_Integer v = lua_tointeger(L, -1);
      if (v < 0 || v >= count) r.expected(Reader::at(p, int(i)), what, -1);
      chosen.insert(int(v));
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }
  if (r.field(-1, "where")) {
    const std::string p = Reader::join(path, "where");
    if (!lua_isfunction(L, -1)) r.expected(p, "a function(x, y, z) returning true for pinned vertices", -1);
    const Points X = mesh_positions(*it);
    for (int v = 0; v < count; ++v) {
      lua_pushvalue(L, -1);
      for (int c = 0; c < 3; ++c) lua_pushnumber(L, X(v, c));
      std::string err;
      if (!lua.call(3, 1, err, false)) r.fail(p, "error at vertex " + std::to_string(v) + ": " + err);
      if (lua_toboolean(L, -1)) chosen.insert(v);
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }
  if (chosen.empty()) r.fail(path, "selects no vertex (give 'vertices' or a 'where' that matches)");
  pin.vertices.assign(chosen.begin(), chosen.end());
}

void read_obstacle(const Reader& r, const std::string& path, const std::filesystem::path& dir, ObstacleDef& o) {
  lua_State* L = r.L;
  if (!lua_istable(L, -1)) r.expected(path, "an obstacle table", -1);
  static const char* const kShapes[] = {"sphere", "box", "capsule", "hull", "mesh", "plane"};
  r.keys(-1, path,
         {"name", "sphere", "box", "capsule", "hull", "mesh", "plane", "position", "rotation", "velocity",
          "angular_velocity", "friction"});
  if (!r.string(-1, "name", path, o.name)) r.fail(path, "missing key 'name'");
  if (o.name.empty()) {
    rawfield(L, -1, "name");
    r.expected(Reader::join(path, "name"), "a non-empty name", -1);
  }
  const char* shape = nullptr;
  for (const char* k : kShapes) {
    if (!r.field(-1, k)) continue;
    lua_pop(L, 1);
    if (shape)
      r.fail(Reader::join(path, k), std::string("a second shape (the obstacle already has '") + shape +
                                        "'; expected exactly one of sphere, box, capsule, hull, mesh, plane)");
    shape = k;
  }
  if (!shape) r.fail(path, "missing its shape (expected exactly one of sphere, box, capsule, hull, mesh, plane)");
  const std::string p = Reader::join(path, shape);
  const std::string_view s(shape);
  ShapeDef& sh = o.shape;
  auto positive = [](double v) { return v > 0; };
  rawfield(L, -1, shape);
  if (!lua_istable(L, -1)) r.expected(p, "a table", -1);
  if (s == "sphere") {
    sh.kind = ShapeKind::Sphere;
    r.keys(-1, p, {"radius"});
    r.number(-1, "radius", p, sh.radius, positive, "a number > 0 (m)");
  } else if (s == "box") {
    sh.kind = ShapeKind::Box;
    r.keys(-1, p, {"size"});
    if (r.field(-1, "size")) {
      const std::string what = "three numbers > 0 {x, y, z} (m)";
      const auto a = r.numbers<3>(Reader::join(p, "size"), what);
      if (!(a[0] > 0 && a[1] > 0 && a[2] > 0)) r.expected(Reader::join(p, "size"), what, -1);
      sh.size = Vec3(a[0], a[1], a[2]);
      lua_pop(L, 1);
    }
  } else if (s == "capsule") {
    sh.kind = ShapeKind::Capsule;
    r.keys(-1, p, {"radius", "length"});
    r.number(-1, "radius", p, sh.radius, positive, "a number > 0 (m)");
    r.number(
        -1, "length", p, sh.length, [](double v) { return v >= 0; }, "a number >= 0 (m)");
  } else if (s == "plane") {
    sh.kind = ShapeKind::Plane;
    r.keys(-1, p, {"normal", "offset"});
    r.vec3(-1, "normal", p, sh.normal, "a non-zero vector {x, y, z} (the side it points to is free)");
    if (!(sh.normal.norm() > 0)) {
      rawfield(L, -1, "normal");
      r.expected(Reader::join(p, "normal"), "a non-zero vector {x, y, z} (the side it points to is free)", -1);
    }
    r.number(
        -1, "offset", p, sh.offset, [](double) { return true; }, "a number (m): the plane is normal . x = offset");
    for (const char* k : {"position", "rotation"})
      if (r.field(-2, k)) {
        r.fail(Reader::join(path, k),
               "a plane is placed by its normal and offset (plane.normal, plane.offset), not by " + std::string(k));
      }
  } else {
    sh.kind = s == "hull" ? ShapeKind::Hull : ShapeKind::Mesh;
    r.keys(-1, p, {"file", "scale", "translate"});
    read_file_mesh(r, p, dir, sh.file);
  }
  lua_pop(L, 1);
  const std::string m = "a list of three numbers {x, y, z} (m)";
  r.vec3(-1, "position", path, o.position, m);
  if (r.field(-1, "rotation")) {
    const std::string rp = Reader::join(path, "rotation");
    if (!lua_istable(L, -1)) r.expected(rp, "a table {axis = {x, y, z}, angle = rad}", -1);
    r.keys(-1, rp, {"axis", "angle"});
    r.vec3(-1, "axis", rp, o.axis);
    if (!(o.axis.norm() > 0)) {
      rawfield(L, -1, "axis");
      r.expected(Reader::join(rp, "axis"), "a non-zero vector {x, y, z}", -1);
    }
    r.number(
        -1, "angle", rp, o.angle, [](double) { return true; }, "a number (rad)");
    lua_pop(L, 1);
  }
  r.vec3(-1, "velocity", path, o.velocity, "a list of three numbers {x, y, z} (m/s)");
  r.vec3(-1, "angular_velocity", path, o.angular_velocity, "a list of three numbers {x, y, z} (rad/s)");
  r.number(
      -1, "friction", path, o.friction, [](double v) { return v >= 0; }, "a number >= 0 (Coulomb coefficient)");
}

void read_collisions(const Reader& r, const std::string& path, CollisionDef& c) {
  lua_State* L = r.L;
  if (!lua_istable(L, -1)) r.expected(path, "a table {response, thickness, self, ...}", -1);
  r.keys(-1, path,
         {"response", "thickness", "self", "max_iterations", "failsafe", "allow_remaining", "with_strain",
          "alternations", "friction", "trace", "resting"});
  if (r.string(-1, "response", path, c.response) && !find_response(c.response)) {
    rawfield(L, -1, "response");
    r.expected(Reader::join(path, "response"), quoted_names(response_names()), -1);
  }
  r.number(
      -1, "thickness", path, c.thickness, [](double v) { return v > 0; }, "a number > 0 (m)");
  r.boolean(-1, "self", path, c.self);
  r.integer(
      -1, "max_iterations", path, c.max_iterations, [](int v) { return v >= 1; }, "an integer >= 1");
  r.boolean(-1, "failsafe", path, c.failsafe);
  r.boolean(-1, "allow_remaining", path, c.allow_remaining);
  r.boolean(-1, "with_strain", path, c.with_strain);
  r.integer(
      -1, "alternations", path, c.alternations, [](int v) { return v >= 1; }, "an integer >= 1 (iiz+sl)");
  r.boolean(-1, "trace", path, c.trace);
  r.boolean(-1, "resting", path, c.resting);
  r.number(
      -1, "friction", path, c.friction, [](double v) { return v >= 0; }, "a number >= 0 (Coulomb coefficient)");
}

void read_render(const Reader& r, const std::string& path, RenderDef& d) {
  lua_State* L = r.L;
  if (lua_isboolean(L, -1)) {
    d.enabled = lua_toboolean(L, -1);
    return;
  }
  if (!lua_istable(L, -1)) r.expected(path, "a table, or false for no images", -1);
  r.keys(-1, path,
         {"enabled", "every", "width", "height", "overlay", "ground", "ground_height", "wireframe", "solver_plot",
          "strain_range", "scalar", "speed_range", "camera"});
  r.boolean(-1, "enabled", path, d.enabled);
  r.integer(
      -1, "every", path, d.every, [](int v) { return v >= 1; }, "an integer >= 1 (steps per frame)");
  r.integer(
      -1, "width", path, d.width, [](int v) { return v >= 16 && v <= 8192; }, "an integer in [16, 8192] (pixels)");
  r.integer(
      -1, "height", path, d.height, [](int v) { return v >= 16 && v <= 8192; }, "an integer in [16, 8192] (pixels)");
  r.boolean(-1, "overlay", path, d.overlay);
  r.boolean(-1, "ground", path, d.ground);
  r.boolean(-1, "wireframe", path, d.wireframe);
  r.boolean(-1, "solver_plot", path, d.solver_plot);
  double gh = 0;
  if (r.field(-1, "ground_height")) {
    lua_pop(L, 1);
    r.number(
        -1, "ground_height", path, gh, [](double) { return true; }, "a number (m)");
    d.ground_height = gh;
  }
  if (r.field(-1, "strain_range")) {
    const std::string p = Reader::join(path, "strain_range");
    const std::string what = "{lo, hi} with 0 < lo < 1 < hi";
    const auto a = r.numbers<2>(p, what);
    if (!(a[0] > 0 && a[0] < 1 && a[1] > 1)) r.expected(p, what, -1);
    d.strain_range = {a[0], a[1]};
    lua_pop(L, 1);
  }
  if (r.string(-1, "scalar", path, d.scalar) && d.scalar != "strain" && d.scalar != "stretch_u" &&
      d.scalar != "stretch_v" && d.scalar != "speed" && d.scalar != "contacts" && d.scalar != "shear") {
    rawfield(L, -1, "scalar");
    r.expected(Reader::join(path, "scalar"),
               "\"strain\", \"stretch_u\", \"stretch_v\", \"shear\", \"speed\" or \"contacts\"", -1);
  }
  if (r.field(-1, "speed_range")) {
    const std::string p = Reader::join(path, "speed_range");
    const std::string what = "{lo, hi} with 0 <= lo < hi (m/s)";
    const auto a = r.numbers<2>(p, what);
    if (!(a[0] >= 0 && a[0] < a[1])) r.expected(p, what, -1);
    d.speed_range = {a[0], a[1]};
    lua_pop(L, 1);
  }
  if (r.field(-1, "camera")) {
    const std::string p = Reader::join(path, "camera");
    if (!lua_istable(L, -1)) r.expected(p, "a table {eye, target, up, fov}", -1);
    r.keys(-1, p, {"eye", "target", "up", "fov"});
    Vec3 v;
    if (r.vec3(-1, "eye", p, v)) d.camera.eye = v;
    if (r.vec3(-1, "target", p, v)) d.camera.target = v;
    r.vec3(-1, "up", p, d.camera.up);
    if (d.camera.up.norm() == 0) r.fail(Reader::join(p, "up"), "expected a non-zero vector");
    r.number(
        -1, "fov", p, d.camera.fov, [](double f) { return f > 1 && f < 179; }, "a number in (1, 179) (degrees)");
    if (d.camera.eye && d.camera.target && (*d.camera.eye - *d.camera.target).norm() == 0)
      r.fail(p, "eye and target coincide");
    lua_pop(L, 1);
  }
}

}  // namespace

LoadedScene load_scene(const std::string& path, const SandboxLimits& limits) {
  return load_scene_source(read_file(path), path, limits);
}

// The scene script run in the sandbox, then every top-level key read in the order the model needs
// them; each reader above is a function, this is their sequence with the cross-checks between them.
LoadedScene load_scene_source(const std::string& source, const std::string& path, const SandboxLimits& limits) {
  auto lua = std::make_unique<LuaSandbox>(limits);
  lua_State* L = lua->L();
  std::string err;
  if (!lua->load(source, path, err)) throw SceneError(err);
  if (!lua->call(0, 1, err)) throw SceneError(err.rfind(path, 0) == 0 ? err : path + ": " + err);
  const SourceMap map(source);
  Reader r(L, path, &map);
  if (!lua_istable(L, -1)) r.expected("scene", "the script to return a scene table", -1);
  const int top = lua_gettop(L);
  r.keys(top, "",
         {"name", "dt", "steps", "gravity", "newton", "materials", "meshes", "pins", "glue", "obstacles", "ground",
          "collisions", "render", "on_step", "strict", "substeps"});

  LoadedScene out;
  Scene& scene = out.scene;
  SimDef& sim = scene.sim;
  scene.path = path;
  scene.name = std::filesystem::path(path).stem().string();
  r.string(top, "name", "", scene.name);
  r.number(
      top, "dt", "", sim.dt, [](double v) { return v > 0 && v <= 1; }, "a number in (0, 1] (s)");
  r.integer(
      top, "steps", "", sim.steps, [](int v) { return v >= 0; }, "an integer >= 0");
  r.vec3(top, "gravity", "", sim.gravity, "a list of three numbers {x, y, z} (m/s^2)");
  r.boolean(top, "strict", "", sim.strict);
  if (r.field(top, "substeps")) {
    if (lua_isboolean(L, -1)) {
      sim.substeps.enabled = lua_toboolean(L, -1);
    } else {
      if (!lua_istable(L, -1))
        r.expected("substeps", "false, or a table {max = N, obstacle_travel = f, budget_s = s}", -1);
      r.keys(-1, "substeps", {"max", "obstacle_travel", "budget_s"});
      r.integer(
          -1, "max", "substeps", sim.substeps.max, [](int v) { return v >= 1 && v <= 1024; },
          "an integer in 1..1024 (the most substeps a step may take)");
      r.number(
          -1, "obstacle_travel", "substeps", sim.substeps.obstacle_travel, [](double v) { return v >= 0 && v <= 1e3; },
          "a number in [0, 1000] (per substep, the furthest an obstacle moves, in edges of the elements it may touch; "
          "0: "
          "no planned substeps)");
      r.number(
          -1, "budget_s", "substeps", sim.substeps.budget_s, [](double v) { return v >= 0; },
          "a number >= 0 (s of wall time per step after which no finer retry starts; 0: no budget)");
    }
    lua_pop(L, 1);
  }
  if (r.field(top, "newton")) {
    if (!lua_istable(L, -1)) r.expected("newton", "a table {max_iterations, tolerance}", -1);
    r.keys(-1, "newton",
           {"max_iterations", "tolerance", "decrease_tolerance", "exact_hessian", "reuse_factor", "extrapolate"});
    r.integer(
        -1, "max_iterations", "newton", sim.newton.max_iterations, [](int v) { return v >= 1 && v <= 10000; },
        "an integer in [1, 10000]");
    r.number(
        -1, "tolerance", "newton", sim.newton.tolerance, [](double v) { return v > 0; }, "a number > 0 (m/s)");
    r.number(
        -1, "decrease_tolerance", "newton", sim.newton.decrease_tolerance, [](double v) { return v >= 0 && v < 1; },
        "a number in [0, 1) (fraction of the incremental potential)");
    r.boolean(-1, "exact_hessian", "newton", sim.newton.exact_hessian);
    r.boolean(-1, "reuse_factor", "newton", sim.newton.reuse_factor);
    r.boolean(-1, "extrapolate", "newton", sim.newton.extrapolate);
    lua_pop(L, 1);
  }

  // materials: a map from name to definition, in name order
  // optional: meshes may name presets directly
  if (!r.field(top, "materials")) lua_newtable(L);
  if (!lua_istable(L, -1)) r.expected("materials", "a table of named materials", -1);
  {
    std::vector<std::string> names;
    lua_pushnil(L);
    while (lua_next(L, -2)) {
      lua_pop(L, 1);
      if (lua_type(L, -1) != LUA_TSTRING) {
        lua_pop(L, 1);
        r.fail("materials", "expected named entries (materials = { cotton = {...} })");
      }
      names.push_back(lua_tostring(L, -1));
    }
    std::sort(names.begin(), names.end());
    for (const auto& n : names) {
      MaterialDef m;
      m.name = n;
      rawfield(L, -1, n.c_str());
      read_material(r, "materials." + n, m);
      lua_pop(L, 1);
      sim.materials.push_back(m);
    }
  }
  lua_pop(L, 1);

  if (!r.field(top, "meshes")) r.fail("meshes", "missing (expected a list of meshes)");
  if (!lua_istable(L, -1) || rawlen(L, -1) < 1) r.expected("meshes", "a non-empty list of meshes", -1);
  for (lua_Integer i = 1, n = rawlen(L, -1); i <= n; ++i) {
    lua_rawgeti(L, -1, i);
    MeshDef m;
    read_mesh(r, Reader::at("meshes", int(i)), std::filesystem::path(path).parent_path(), sim, m);
    for (const auto& o : sim.meshes)
      if (o.name == m.name) r.fail(Reader::at("meshes", int(i)) + ".name", "duplicate mesh name '" + m.name + "'");
    sim.meshes.push_back(m);
    lua_pop(L, 1);
  }
  lua_pop(L, 1);

  std::vector<std::string> pin_names;
  if (r.field(top, "pins")) {
    if (!lua_istable(L, -1)) r.expected("pins", "a list of pins", -1);
    std::set<int> used;
    for (lua_Integer i = 1, n = rawlen(L, -1); i <= n; ++i) {
      lua_rawgeti(L, -1, i);
      PinDef p;
      const std::string path_i = Reader::at("pins", int(i));
      read_pin(r, *lua, path_i, sim, p);
      if (std::find(pin_names.begin(), pin_names.end(), p.name) != pin_names.end())
        r.fail(path_i + ".name", "duplicate pin name '" + p.name + "'");
      int offset = 0;
      for (int k = 0; k < p.mesh; ++k) offset += mesh_vertex_count(sim.meshes[k]);
      for (int v : p.vertices)
        if (!used.insert(offset + v).second)
          r.fail(path_i,
                 "vertex " + std::to_string(v) + " of mesh '" + sim.meshes[p.mesh].name + "' is already pinned");
      pin_names.push_back(p.name);
      sim.pins.push_back(std::move(p));
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }

  if (r.field(top, "glue")) {
    if (!lua_istable(L, -1)) r.expected("glue", "a list of glue pairs", -1);
    for (lua_Integer i = 1, n = rawlen(L, -1); i <= n; ++i) {
      lua_rawgeti(L, -1, i);
      const std::string path = Reader::at("glue", int(i));
      if (!lua_istable(L, -1))
        r.expected(path, "a table {mesh = ..., vertices = {a, b}, normal = {x, y, z}, range = {d_min, d_max}}", -1);
      r.keys(-1, path, {"mesh", "vertices", "normal", "range"});
      GlueDef g;
      std::string mesh;
      if (!r.string(-1, "mesh", path, mesh)) r.fail(path, "missing key 'mesh'");
      auto it = std::find_if(sim.meshes.begin(), sim.meshes.end(), [&](const MeshDef& d) { return d.name == mesh; });
      if (it == sim.meshes.end()) {
        rawfield(L, -1, "mesh");
        r.expected(Reader::join(path, "mesh"), "the name of a mesh in 'meshes'", -1);
      }
      g.mesh = int(it - sim.meshes.begin());
      const int count = mesh_vertex_count(*it);
      if (!r.field(-1, "vertices")) r.fail(path, "missing key 'vertices' (two vertex indices)");
      const std::string vp = Reader::join(path, "vertices");
      const std::string what =
          "two different vertex indices in [0, " + std::to_string(count - 1) + "] of mesh '" + mesh + "'";
      const auto v = r.numbers<2>(vp, what);
      for (double x : v)
        if (x != std::floor(x) || x < 0 || x >= count) r.expected(vp, what, -1);
      if (v[0] == v[1]) r.expected(vp, what, -1);
      g.a = int(v[0]);
      g.b = int(v[1]);
      lua_pop(L, 1);
      if (!r.vec3(-1, "normal", path, g.normal)) r.fail(path, "missing key 'normal'");
      if (!(g.normal.norm() > 0)) {
        rawfield(L, -1, "normal");
        r.expected(Reader::join(path, "normal"), "a non-zero vector {x, y, z}", -1);
      }
      if (!r.field(-1, "range")) r.fail(path, "missing key 'range' ({d_min, d_max}, m)");
      const std::string rp = Reader::join(path, "range");
      const auto d = r.numbers<2>(rp, "{d_min, d_max} with d_min <= d_max (m)");
      if (d[0] > d[1]) r.expected(rp, "{d_min, d_max} with d_min <= d_max (m)", -1);
      g.d_min = d[0];
      g.d_max = d[1];
      lua_pop(L, 1);
      const MaterialDef& mat = sim.materials[it->material];
      if (!mat.strain_limits || !mat.limiting.enabled)
        r.fail(path,
               "glue is enforced by the strain projection: mesh '" + mesh + "' needs strain_limits on its material");
      sim.glue.push_back(g);
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }

  // after the pins: on_step's result names both, so an obstacle cannot take a pin's name
  std::vector<std::string> obstacle_names;
  if (r.field(top, "obstacles")) {
    if (!lua_istable(L, -1)) r.expected("obstacles", "a list of obstacles", -1);
    // a table of named obstacles has no list part and would be read as none
    lua_Integer entries = 0;
    for (lua_pushnil(L); lua_next(L, -2); lua_pop(L, 1)) ++entries;
    if (entries != rawlen(L, -1))
      r.fail("obstacles", "expected a list of obstacles { {name = ..., sphere = ...}, ... }, got named entries");
    for (lua_Integer i = 1, n = rawlen(L, -1); i <= n; ++i) {
      lua_rawgeti(L, -1, i);
      ObstacleDef o;
      const std::string path_i = Reader::at("obstacles", int(i));
      read_obstacle(r, path_i, std::filesystem::path(path).parent_path(), o);
      if (std::find(obstacle_names.begin(), obstacle_names.end(), o.name) != obstacle_names.end())
        r.fail(path_i + ".name", "duplicate obstacle name '" + o.name + "'");
      if (std::find(pin_names.begin(), pin_names.end(), o.name) != pin_names.end())
        r.fail(path_i + ".name", "'" + o.name + "' is already a pin's name (on_step results name both)");
      obstacle_names.push_back(o.name);
      sim.obstacles.push_back(std::move(o));
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }

  // a solid floor: a half-space obstacle named "ground", drawn as the ground at its height
  if (r.field(top, "ground")) {
    if (!lua_istable(L, -1)) r.expected("ground", "a table {height = h} (a solid floor at y = h)", -1);
    r.keys(-1, "ground", {"height", "friction"});
    ObstacleDef o;
    o.name = "ground";
    o.shape.kind = ShapeKind::Plane;
    o.shape.ground = true;
    r.number(
        -1, "height", "ground", o.shape.offset, [](double) { return true; }, "a number (m)");
    r.number(
        -1, "friction", "ground", o.friction, [](double v) { return v >= 0; }, "a number >= 0 (Coulomb coefficient)");
    if (std::find(obstacle_names.begin(), obstacle_names.end(), o.name) != obstacle_names.end() ||
        std::find(pin_names.begin(), pin_names.end(), o.name) != pin_names.end())
      r.fail("ground", "the ground is an obstacle named 'ground', and that name is already taken");
    obstacle_names.push_back(o.name);
    if (!scene.render.ground_height) scene.render.ground_height = o.shape.offset;
    sim.obstacles.push_back(std::move(o));
    lua_pop(L, 1);
  }

  if (r.field(top, "collisions")) {
    CollisionDef c;
    read_collisions(r, "collisions", c);
    sim.collisions = c;
    lua_pop(L, 1);
  }

  if (r.field(top, "render")) {
    read_render(r, "render", scene.render);
    lua_pop(L, 1);
  }

  int on_step = -1, on_step_line = 0;
  if (r.field(top, "on_step")) {
    if (!lua_isfunction(L, -1)) r.expected("on_step", "a function(t, step)", -1);
    lua_Debug ar;
    lua_pushvalue(L, -1);
    if (lua_getinfo(L, ">S", &ar) && ar.linedefined > 0) on_step_line = ar.linedefined;
    on_step = luaL_ref(L, LUA_REGISTRYINDEX);
  }
  lua_settop(L, 0);

  // what only the engine can check (degenerate elements, ...) still names the file
  try {
    (void)build_model(sim);
  } catch (const DefinitionError& e) {
    throw SceneError(path + ": " + e.what());
  }
  out.script = std::make_unique<SceneScript>(std::move(lua), path, on_step, std::move(pin_names),
                                             std::move(obstacle_names), on_step_line);
  return out;
}

void ScriptMotion::apply(const Model& model, State& state) const {
  for (const auto& [group, tf] : pins) set_pin_transform(model, state, group, tf);
  for (const auto& [obstacle, tf] : obstacles) set_obstacle_transform(model, state, obstacle, tf);
}

SceneScript::SceneScript(std::unique_ptr<LuaSandbox> lua, std::string file, int on_step_ref,
                         std::vector<std::string> pin_names, std::vector<std::string> obstacle_names, int on_step_line)
    : lua_(std::move(lua)),
      file_(std::move(file)),
      on_step_ref_(on_step_ref),
      pin_names_(std::move(pin_names)),
      obstacle_names_(std::move(obstacle_names)),
      on_step_line_(on_step_line) {}

ScriptMotion SceneScript::on_step(double t, int step) {
  ScriptMotion out;
  if (on_step_ref_ < 0) return out;
  lua_State* L = lua_->L();
  lua_rawgeti(L, LUA_REGISTRYINDEX, on_step_ref_);
  lua_pushnumber(L, t);
  lua_pushinteger(L, step);
  std::string err;
  const std::string where = "on_step at step " + std::to_string(step);
  if (!lua_->call(2, 1, err))
    throw SceneError(err.rfind(file_, 0) == 0 ? err + " (" + where + ")" : file_ + ": " + where + ": " + err);
  // its result's keys have no lines of their own: name the function's
  Reader r(L, on_step_line_ > 0 ? file_ + ":" + std::to_string(on_step_line_) : file_, nullptr, where);
  if (lua_isnil(L, -1)) {
    lua_pop(L, 1);
    return out;
  }
  if (!lua_istable(L, -1))
    r.expected("result", "nil or a table {pin_or_obstacle_name = {translate = ..., rotate = ...}}", -1);
  lua_pushnil(L);
  while (lua_next(L, -2)) {
    if (lua_type(L, -2) != LUA_TSTRING) r.fail("result", "expected a table keyed by pin and obstacle names");
    const std::string name = lua_tostring(L, -2);
    const auto pin = std::find(pin_names_.begin(), pin_names_.end(), name);
    const auto obstacle = std::find(obstacle_names_.begin(), obstacle_names_.end(), name);
    if (pin == pin_names_.end() && obstacle == obstacle_names_.end())
      r.fail(name, "not a pin or obstacle of this scene");
    if (!lua_istable(L, -1)) r.expected(name, "a table {translate, rotate}", -1);
    PinTransform tf;
    r.keys(-1, name, {"translate", "rotate"});
    r.vec3(-1, "translate", name, tf.translate, "a list of three numbers (m)");
    if (r.field(-1, "rotate")) {
      const std::string p = name + ".rotate";
      if (!lua_istable(L, -1)) r.expected(p, "a table {axis, angle, center}", -1);
      r.keys(-1, p, {"axis", "angle", "center"});
      r.vec3(-1, "axis", p, tf.axis);
      if (tf.axis.norm() == 0) r.fail(p + ".axis", "expected a non-zero vector");
      r.number(
          -1, "angle", p, tf.angle, [](double) { return true; }, "a number (rad)");
      r.vec3(-1, "center", p, tf.center, "a list of three numbers (m)");
      lua_pop(L, 1);
    }
    if (pin != pin_names_.end())
      out.pins.emplace_back(int(pin - pin_names_.begin()), tf);
    else
      out.obstacles.emplace_back(int(obstacle - obstacle_names_.begin()), tf);
    lua_pop(L, 1);
  }
  lua_settop(L, 0);
  return out;
}

}  // namespace taut
