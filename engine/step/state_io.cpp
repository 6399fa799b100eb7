#include "engine/step/state_io.hpp"

#include <cstdint>
#include <cstring>
#include <type_traits>

namespace taut {

namespace {

// Bumped whenever State's fields change: an old checkpoint is refused, not misread.
constexpr char kMagic[8] = {'T', 'A', 'U', 'T', 'S', 'T', '0', '3'};

class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod(uint64_t(v.size()));
    for (const T& x : v) pod(x);
  }
  void points(const Points& p) {
    pod(uint64_t(p.rows()));
    out_.append(reinterpret_cast<const char*>(p.data()), sizeof(double) * size_t(p.size()));
  }
  void pose(const Pose& p) {
    for (int i = 0; i < 9; ++i) pod(p.R.data()[i]);
    for (int i = 0; i < 3; ++i) pod(p.t[i]);
  }
  void poses(const std::vector<Pose>& v) {
    pod(uint64_t(v.size()));
    for (const Pose& p : v) pose(p);
  }
  std::string out_;
};

class Reader {
 public:
  explicit Reader(const std::string& in) : in_(in) {}
  template <class T>
  T pod() {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T));
    T v;
    std::memcpy(&v, in_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  uint64_t count(uint64_t max_items, size_t item_bytes) {
    const uint64_t n = pod<uint64_t>();
    if (n > max_items || n > (in_.size() - at_) / item_bytes)
      throw StateFormatError("a count is out of range (corrupt)");
    return n;
  }
  template <class T>
  std::vector<T> vec() {
    std::vector<T> v(count(in_.size(), sizeof(T)));
    for (T& x : v) x = pod<T>();
    return v;
  }
  Points points(const char* what, Eigen::Index rows) {
    const uint64_t n = count(in_.size(), 3 * sizeof(double));
    if (rows >= 0 && Eigen::Index(n) != rows)
      throw StateFormatError(std::string(what) + " has " + std::to_string(n) + " rows, the model " +
                             std::to_string(rows));
    Points p(Eigen::Index(n), 3);
    std::memcpy(p.data(), in_.data() + at_, sizeof(double) * size_t(p.size()));
    at_ += sizeof(double) * size_t(p.size());
    return p;
  }
  Pose pose() {
    Pose p;
    for (int i = 0; i < 9; ++i) p.R.data()[i] = pod<double>();
    for (int i = 0; i < 3; ++i) p.t[i] = pod<double>();
    return p;
  }
  std::vector<Pose> poses(const char* what, size_t expected) {
    std::vector<Pose> v(count(in_.size(), 12 * sizeof(double)));
    if (v.size() != expected)
      throw StateFormatError(std::string(what) + ": " + std::to_string(v.size()) + " poses, the model has " +
                             std::to_string(expected));
    for (Pose& p : v) p = pose();
    return v;
  }
  void need(size_t n) const {
    if (in_.size() - at_ < n) throw StateFormatError("truncated");
  }
  bool done() const { return at_ == in_.size(); }

 private:
  const std::string& in_;
  size_t at_ = 0;
};

void write_strain(Writer& w, const std::vector<ElementStrain>& v) {
  w.pod(uint64_t(v.size()));
  for (const ElementStrain& e : v) {
    w.pod(e.sigma_min);
    w.pod(e.sigma_max);
    w.pod(uint8_t(e.flipped));
    w.pod(e.warp);
    w.pod(e.weft);
    w.pod(e.shear);
  }
}

std::vector<ElementStrain> read_strain(Reader& r, size_t elements) {
  std::vector<ElementStrain> v(r.count(elements, 5 * sizeof(double) + 1));
  for (ElementStrain& e : v) {
    e.sigma_min = r.pod<double>();
    e.sigma_max = r.pod<double>();
    e.flipped = r.pod<uint8_t>() != 0;
    e.warp = r.pod<double>();
    e.weft = r.pod<double>();
    e.shear = r.pod<double>();
  }
  return v;
}

}  // namespace

std::string save_state(const State& s) {
  Writer w;
  w.out_.append(kMagic, sizeof kMagic);
  w.points(s.x);
  w.points(s.v);
  w.points(s.target);
  w.poses(s.obstacles);
  w.poses(s.obstacle_target);
  w.vec(s.obstacle_scripted);
  w.poses(s.pin_poses);
  w.poses(s.pin_target_poses);
  w.vec(s.pin_scripted);
  w.pod(s.t);
  w.pod(int64_t(s.step));
  w.points(s.last_valid.x);
  w.pod(int64_t(s.last_valid.step));
  write_strain(w, s.tri_strain);
  write_strain(w, s.tet_strain);
  w.pod(uint64_t(s.strain_memory.size()));
  for (const StrainMemory& m : s.strain_memory) {
    w.pod(int64_t(m.global_iterations));
    w.pod(m.at_limit_share);
    w.pod(int64_t(m.global_hold));
    w.vec(m.duals);
    w.points(m.correction);
  }
  return std::move(w.out_);
}

State load_state(const std::string& bytes, const Model& model) {
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw StateFormatError("not a state of this version of taut");
  Reader r(bytes);
  for (size_t i = 0; i < sizeof kMagic; ++i) (void)r.pod<char>();
  const Eigen::Index nv = model.num_vertices();
  State s;
  s.x = r.points("x", nv);
  s.v = r.points("v", nv);
  s.target = r.points("target", nv);
  s.obstacles = r.poses("obstacles", model.obstacles.size());
  s.obstacle_target = r.poses("obstacle targets", model.obstacles.size());
  s.obstacle_scripted = r.vec<char>();
  s.pin_poses = r.poses("pin poses", model.pins.size());
  s.pin_target_poses = r.poses("pin targets", model.pins.size());
  s.pin_scripted = r.vec<char>();
  if (s.obstacle_scripted.size() != model.obstacles.size() || s.pin_scripted.size() != model.pins.size())
    throw StateFormatError("its obstacles or pins do not match the model's");
  s.t = r.pod<double>();
  s.step = int(r.pod<int64_t>());
  s.last_valid.x = r.points("the last valid configuration", -1);
  if (s.last_valid.x.rows() != 0 && s.last_valid.x.rows() != nv)
    throw StateFormatError("its last valid configuration does not match the model's vertices");
  s.last_valid.step = int(r.pod<int64_t>());
  s.tri_strain = read_strain(r, model.tris.size());
  s.tet_strain = read_strain(r, model.tets.size());
  const uint64_t meshes = r.count(model.meshes.size(), 1);
  s.strain_memory.resize(meshes);
  for (StrainMemory& m : s.strain_memory) {
    m.global_iterations = int(r.pod<int64_t>());
    m.at_limit_share = r.pod<double>();
    m.global_hold = int(r.pod<int64_t>());
    m.duals = r.vec<double>();
    m.correction = r.points("a strain stage's correction", -1);
  }
  if (!r.done()) throw StateFormatError("trailing bytes (corrupt, or another version)");
  return s;
}

}  // namespace taut
