#include "engine/solvers/ipm.hpp"
#include "engine/solvers/small_dense.hpp"
#include "engine/stop.hpp"
#include "engine/timer.hpp"

#include "engine/blas.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <new>

#include <sys/mman.h>

namespace taut {
namespace {

// Per-element loops run in parallel above 256 elements. Collision zones of 1,000 to 2,000
// elements (ball_three_layers) took 23% less time than with the earlier 2,000; thresholds from 64
// to 1,000 measured the same.
bool parallel_loop(std::size_t elements) { return elements > 256; }

// Normal matrices of at least this many unknowns are ordered by nested dissection (see the analysis).
constexpr long kNestedDissectionUnknowns = 20000;

// Allocator for the per-element arrays (tens of MB at 10k elements). On a VM a first-touch page
// fault costs microseconds, and 4 KiB pages made allocating them 0.2 s of a 1.3 s solve at 9,600
// triangles; 2 MiB pages (transparent huge pages on request) take that to a few ms.
template <typename T>
struct BigAlloc {
  using value_type = T;
  static constexpr size_t kHuge = size_t(2) << 20;
  static constexpr std::align_val_t kAlign{alignof(T) < 64 ? 64 : alignof(T)};
  BigAlloc() = default;
  template <typename U>
  BigAlloc(const BigAlloc<U>&) {}
  T* allocate(size_t n) {
    const size_t bytes = n * sizeof(T);
    if (bytes < 4 * kHuge) return static_cast<T*>(::operator new(bytes, kAlign));
    const size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
    void* p = std::aligned_alloc(kHuge, rounded);
    if (!p) throw std::bad_alloc();
    madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without THP this is plain memory
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t n) {
    if (n * sizeof(T) < 4 * kHuge)
      ::operator delete(p, kAlign);
    else
      std::free(p);
  }
  template <typename U>
  bool operator==(const BigAlloc<U>&) const {
    return true;
  }
};
template <typename T>
using BigVector = std::vector<T, BigAlloc<T>>;

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat9 = Eigen::Matrix<double, 9, 9>;
using Mat12 = Eigen::Matrix<double, 12, 12>;
using MatS = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 12, 12>;  // small, no heap
using VecS = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 12, 1>;

// One PSD block with its Nesterov-Todd scaling: R^T z R = R^-1 s R^-T = diag(lam), W = R R^T,
// so that s = W z W and H(U) = W^-1 U W^-1 = Wi U Wi.
template <int K>
struct Cone {
  using M = Eigen::Matrix<double, K, K>;
  using V = Eigen::Matrix<double, K, 1>;
  M s, z, Rinv, Wi;
  V lam;
  M rs, Y, ds, dz;  // primal residual, scaled complementarity term (lam <> bs), directions
  M rsh, dsh;       // rs and ds in the scaled space: R^-1 rs R^-T (per iteration), R^-1 ds R^-T

  // NT scaling from Cholesky factors: with M = Lz^T Ls = U diag(lam) V^T, R = Ls V lam^-1/2 and
  // R^-1 = lam^-1/2 U^T Lz^T (only R^-1 is formed: every use of R goes through it or lam). V and
  // lam come from the symmetric eigenproblem of M^T M = Ls^T z Ls, whose eigenvalues lam^2 are all
  // close to mu near the central path (well conditioned).
  bool scale() {
    s = 0.5 * (s + s.transpose()).eval();
    z = 0.5 * (z + z.transpose()).eval();
    M Ls, Vm;  // (z's factor itself is not needed: only that z is positive definite)
    if (!small::cholesky<K>(s, Ls) || !small::positive_definite<K>(z)) return false;
    const M LsTz = Ls.transpose() * z;
    const M MtM = LsTz * Ls;
    V ev;
    if (!small::sym_eigen<K>(MtM, ev, Vm) || !(ev[0] > 0.0)) return false;
    lam = ev.cwiseSqrt();
    const V isq = lam.cwiseSqrt().cwiseInverse();
    // U = M V lam^-1, so R^-1 = lam^-1/2 lam^-1 V^T M^T Lz^T = lam^-3/2 V^T Ls^T z
    Rinv = (isq.array().cube().matrix()).asDiagonal() * Vm.transpose() * LsTz;
    Wi = Rinv.transpose() * Rinv;
    rsh = Rinv * rs * Rinv.transpose();  // (residuals() set rs for this iteration)
    return lam.allFinite() && Wi.allFinite();
  }
  // Step to the boundary, at most cap, in the scaled space: s + t ds >= 0 iff diag(lam) + t dsh >= 0
  // and z + t dz >= 0 iff diag(lam) + t (Y - dsh) >= 0 (congruences by R^-1 and R^T; R^T dz R =
  // Y - dsh by dual_direction), so only dsh and Y are needed. The cheap Cholesky test settles most
  // blocks; the others take the least eigenvalue of lam^-1/2 d lam^-1/2.
  double max_step(double cap) const {
    const M dzs = Y - dsh;
    M a = cap * dsh, b = cap * dzs;
    a.diagonal() += lam;
    b.diagonal() += lam;
    if (small::positive_definite<K>(a) && small::positive_definite<K>(b)) return cap;
    const V isq = lam.cwiseSqrt().cwiseInverse();
    auto boundary_of = [&](const M& d) {
      const M m = isq.asDiagonal() * d * isq.asDiagonal();
      V ev;
      if (!small::sym_eigenvalues<K>(m, ev)) return 0.0;
      return ev[0] < 0 ? std::min(cap, -1.0 / ev[0]) : cap;
    };
    return std::min(boundary_of(dsh), boundary_of(dzs));
  }
  // <s + t ds, z + t dz> from the scaled space (the trace is invariant under the congruences)
  double gap_after(double t) const {
    M a = t * dsh, b = t * (Y - dsh);
    a.diagonal() += lam;
    b.diagonal() += lam;
    return a.cwiseProduct(b).sum();
  }
  // Corrector's complementarity term in the scaled space: Y = lam <> bs with
  // bs = -lam o lam - a o b + sigma mu I  (o the Jordan product (XY + YX) / 2), a = R^-1 ds R^-T and
  // b = R^T dz R the predictor's scaled directions. The predictor's dual_direction made
  // b = -diag(lam) - a, so a o b = -(a diag(lam) + diag(lam) a) / 2 - a a: one product instead of six.
  void corrector(double sigma_mu) {
    const M& a = dsh;
    const M aa = a * a;
    for (int i = 0; i < K; ++i)
      for (int j = 0; j < K; ++j) Y(i, j) = a(i, j) + 2.0 * aa(i, j) / (lam[i] + lam[j]);
    for (int i = 0; i < K; ++i) Y(i, i) += (sigma_mu - lam[i] * lam[i]) / lam[i];
  }
  void predictor() {
    Y.setZero();
    Y.diagonal() = -lam;
  }
  // H(Y-term + rs) = R^-T (Y + R^-1 rs R^-T) R^-1, the right-hand side's share of this block
  M rhs_term() const { return Rinv.transpose() * (Y + rsh) * Rinv; }
  // Its top-right 3 x 3 block, all that the upper LMI's adjoint reads (K = 6)
  Mat3 rhs_corner() const { return Rinv.template leftCols<3>().transpose() * (Y + rsh) * Rinv.template rightCols<3>(); }
  // dz from ds in the scaled space, where both terms have the size of lam (no cancellation of
  // large unscaled terms, which would cost the dual residual about eps / mu). The predictor needs
  // only the scaled ds (its step and gap come from the scaled space), the corrector dz as well.
  void scaled_direction() { dsh = Rinv * ds * Rinv.transpose(); }
  void dual_direction() {
    scaled_direction();
    dz = Rinv.transpose() * (Y - dsh) * Rinv;
  }
};

// The upper LMI [[s I, F], [F^T, s I]]: its linear part and the adjoint of that.
Mat6 upper_map(const Mat3& dF) {
  Mat6 m = Mat6::Zero();
  m.topRightCorner<3, 3>() = dF;
  m.bottomLeftCorner<3, 3>() = dF.transpose();
  return m;
}
Mat3 upper_adjoint(const Mat6& Z) { return 2.0 * Z.topRightCorner<3, 3>(); }
// The lower LMI (R^T F + F^T R) / 2 - s_min I.
Mat3 lower_map(const Mat3& R, const Mat3& dF) {
  const Mat3 m = R.transpose() * dF;
  return 0.5 * (m + m.transpose());
}
Mat3 lower_adjoint(const Mat3& R, const Mat3& Z) { return R * Z; }

// A side of a linear row as a scalar cone: s = sign * (a . x) - sign * bound >= 0.
struct RowSide {
  int row;
  double sign, bound;
  double s, z, rs, D, ds, dz;
};

// Sums in element order, whatever the number of threads that filled v. An OpenMP reduction adds
// per-thread partial sums, so its rounding depended on the thread count (and the order in which
// threads finish is unspecified); near the limits of a scene that changed a run's course.
template <class V>
double ordered_sum(const V& v) {
  double t = 0;
  for (const double a : v) t += a;
  return t;
}

class IpmSolver final : public ProjectionSolver {
 public:
  explicit IpmSolver(const SolverSettings& s) : settings_(s) {
    // a factorisation that fails is retried with a shift (assemble_and_factor) and reported in
    // the solve's status; CHOLMOD's own warning on stderr would only repeat it, once per try
    llt_.cholmod().print = 0;
    // Supernodal where the factor is dense enough to pay for it: CHOLMOD chooses per analysis,
    // supernodal when flops / nnz(L) reach the switch (its default, 40). A 2,048-triangle sheet's
    // normal matrix (ratio 63: 111k nonzeros in L, 7 Mflop) factors in 1.24 ms supernodal against
    // 2.8 simplicial. (The switch was 80 until 2026-12-25, from a measurement of stacked layers'
    // collision zones factoring 1.5 times faster simplicial; measured again with today's build and
    // serial OpenBLAS, ball_three_layers' collision stage over 50 steps took 20.3 s at 40 against
    // 21.0 at 80, and issue 20's small scene the same.) Both give LL^T, so a factorisation that is
    // not positive definite fails in the same way.
    auto& c = llt_.cholmod();
    c.supernodal = CHOLMOD_AUTO;
    c.supernodal_switch = 40;
    c.final_asis = 0;
    c.final_ll = 1;
  }
  std::string name() const override { return "ipm"; }
  SolveReport solve(const ProjectionProblem& p, Points& x, bool warm) override {
    return run(p, x, warm, settings_.tolerance, false);
  }
  SolveReport solve_loose(const ProjectionProblem& p, Points& x, bool warm, double tolerance) override {
    return run(p, x, warm, std::max(tolerance, settings_.tolerance), false);
  }
  bool refines() const override { return true; }
  SolveReport refine(const ProjectionProblem& p, Points& x) override {
    return run(p, x, true, settings_.tolerance, true);
  }
  std::vector<double> save_duals() const override;
  bool lower_duals(const ProjectionProblem& p, std::vector<Mat3>& z) const override {
    // (only the duals of an optimal solve: warm_ok_)
    if (!warm_ok_ || prob_ != &p || lo_.size() != p.elements.size()) return false;
    z.assign(p.elements.size(), Mat3::Zero());
    for (size_t k = 0; k < z.size(); ++k)
      if (p.elements[k].lower) z[k] = lo_[k].z;
    return true;
  }
  void restore_duals(const std::vector<double>& d) override {
    pending_ = d;
    restore_pending_ = true;
    warm_ok_ = false;  // what this solver holds no longer counts
  }

 private:
  // One solve to `tol`; `resume` carries the iterate the last solve of p left (which ended optimal)
  // on from where it stopped instead of starting again.
  SolveReport run(const ProjectionProblem& p, Points& x, bool warm, double tol, bool resume);
  bool setup(const ProjectionProblem& p);  // true when the structure (and analysis) was rebuilt
  Mat3 F_of(const ProjElement& e, const Points& x) const {
    Mat3 F = Mat3::Zero();
    for (int a = 0; a < 4; ++a) F += x.row(e.v[a]).transpose() * e.G.row(a);
    return F;
  }
  Mat3 dF_of(const ProjElement& e, const Eigen::VectorXd& dx) const {
    Mat3 F = Mat3::Zero();
    for (int a = 0; a < 4; ++a)
      if (free_[e.v[a]] >= 0) F += dx.segment<3>(3 * free_[e.v[a]]) * e.G.row(a);
    return F;
  }
  double row_delta(const LinearRow& r, const Eigen::VectorXd& dx) const {
    double v = 0;
    for (const auto& t : r.terms)
      if (free_[t.point] >= 0) v += t.coef.dot(dx.segment<3>(3 * free_[t.point]));
    return v;
  }
  // F-space gradient of an element's blocks applied to (upper, lower) matrices.
  Mat3 element_adjoint(size_t k, const Mat6* U, const Mat3* L) const {
    const ProjElement& e = (*prob_).elements[k];
    Mat3 g = Mat3::Zero();
    if (e.upper) g += upper_adjoint(*U);
    if (e.lower) g += lower_adjoint(e.frame, *L);
    return g;
  }
  void add_point_gradient(const ProjElement& e, const Mat3& gF, double scale, Eigen::VectorXd& out) const {
    for (int a = 0; a < 4; ++a)
      if (free_[e.v[a]] >= 0) out.segment<3>(3 * free_[e.v[a]]) += scale * gF * e.G.row(a).transpose();
  }
  // x - x* over the free unknowns
  Eigen::VectorXd displacement(const Points& x) const {
    Eigen::VectorXd d(3 * nfree_);
    for (int i = 0; i < prob_->num_points(); ++i)
      if (free_[i] >= 0) d.segment<3>(3 * free_[i]) = (x.row(i) - prob_->target.row(i)).transpose();
    return d;
  }
  // out += (sum_b K_b) d over the free unknowns (fixed points do not move: their d is 0)
  void add_metric(const Eigen::VectorXd& d, Eigen::VectorXd& out) const {
    for (const MetricBlock& b : prob_->metric) {
      Eigen::Matrix<double, 12, 1> db = Eigen::Matrix<double, 12, 1>::Zero();
      for (int a = 0; a < 4; ++a)
        if (b.v[a] >= 0 && free_[b.v[a]] >= 0) db.segment<3>(3 * a) = d.segment<3>(3 * free_[b.v[a]]);
      Eigen::Matrix<double, 12, 1> kd;
      if (b.v[3] < 0) {  // a triangle's block: its last three rows and columns are 0
        kd.head<9>().noalias() = b.K.topLeftCorner<9, 9>() * db.head<9>();
        kd.tail<3>().setZero();
      } else {
        kd.noalias() = b.K * db;
      }
      for (int a = 0; a < 4; ++a)
        if (b.v[a] >= 0 && free_[b.v[a]] >= 0) out.segment<3>(3 * free_[b.v[a]]) += kd.segment<3>(3 * a);
    }
  }
  void residuals(const Points& x);
  void certificate_forces(std::vector<double>& out) const;
  void assemble_base();
  bool assemble_and_factor();
  void solve_direction(const Eigen::VectorXd& rhs, Eigen::VectorXd& dx);
  // (M + A^T H A) dx element by element, as the dual direction sees the operator
  void apply_normal(const Eigen::VectorXd& dx, Eigen::VectorXd& out);
  // solve_direction, then iterative refinement against apply_normal (see the call)
  void solve_refined(const Eigen::VectorXd& rhs, Eigen::VectorXd& dx);

  SolverSettings settings_;
  const ProjectionProblem* prob_ = nullptr;
  // structure, rebuilt only when the problem's structure changes
  std::vector<int> signature_;
  std::vector<int> free_, shared_;  // per point: free index / shared index, or -1
  int nfree_ = 0, nshared_ = 0;
  struct ElemLocal {
    std::array<int, 4> sh{}, pv{};  // local indices (0..3) of shared and private points
    int nsh = 0, npv = 0;
    std::array<int, 48> slot{};  // per (i, j) of shared points, i, j < 4, column c: first value slot
  };
  std::vector<ElemLocal> local_;
  std::vector<std::vector<int>> row_slot_;        // per row: 3 slots per (i, j) term pair
  std::vector<std::array<int, 48>> metric_slot_;  // per metric block: as ElemLocal::slot, -1 where absent
  std::vector<int> diag_slot_;                    // per shared unknown: its diagonal slot
  Eigen::SparseMatrix<double> N_;
  Eigen::CholmodDecomposition<Eigen::SparseMatrix<double>, Eigen::Lower> llt_;  // LL^T, modes set above
  bool analysed_ = false;
  bool warm_ok_ = false;  // the held iterate (duals) is the optimum of the last solve
  // ... and the whole iterate (slacks, duals, rows) is where that solve of *prob_ stopped, so that
  // refine() can go on from it
  bool resumable_ = false;
  // duals handed in by restore_duals for the next solve (which then ignores what it holds)
  std::vector<double> pending_;
  bool restore_pending_ = false;
  bool load_duals(const std::vector<double>& d);  // into up_, lo_, sides_; false when of another structure
  double shift_ = 0;     // the diagonal shift of the current factorisation (absolute), 0 when none
  bool refine_ = false;  // this iteration's directions are refined (solve_refined)
  int shifts_ = 0;       // this solve's factorisations that needed a shift
  // iterate
  BigVector<Cone<6>> up_;
  BigVector<Cone<3>> lo_;
  std::vector<RowSide> sides_;
  Eigen::VectorXd rx_;        // per free unknown
  Eigen::VectorXd mdx_;       // the objective's gradient at the iterate, M (x - x*) + K (x - x*), per free unknown
  std::vector<double> base_;  // the normal matrix's constant part (masses and metric), in N_'s slots
  // per element: condensed system pieces
  BigVector<MatS> Nc_, Nps_;
  BigVector<Eigen::LLT<MatS>> Ppv_;
  BigVector<Mat3> gF_;
  BigVector<VecS> elim_;  // per element: its private points' share of the condensed right-hand side
  // per-element shares of the sums over elements, added in element order (ordered_sum)
  BigVector<double> part_a_, part_b_;
  SolvePhases ph_;  // this solve's time by phase (reported in SolveReport::phases)
};

// A structure's fingerprint (FNV-1a over its signature), stored with saved duals.
double fingerprint(const std::vector<int>& sig) {
  std::uint64_t h = 1469598103934665603ull;
  for (const int v : sig) {
    h ^= std::uint64_t(std::uint32_t(v));
    h *= 1099511628211ull;
  }
  return double(h >> 11);  // 53 bits: exact in a double
}

// Structural signature: a solve reuses the symbolic analysis when this is unchanged.
std::vector<int> structure_of(const ProjectionProblem& p) {
  std::vector<int> sig;
  sig.reserve(p.fixed.size() + 5 * p.elements.size() + 8 * p.rows.size() + 3);
  sig.push_back(p.num_points());
  for (char f : p.fixed) sig.push_back(f);
  sig.push_back(int(p.elements.size()));
  for (const auto& e : p.elements) {
    for (int a = 0; a < 4; ++a) sig.push_back(e.v[a]);
    sig.push_back((e.upper ? 1 : 0) + (e.lower ? 2 : 0));
  }
  sig.push_back(int(p.rows.size()));
  for (const auto& r : p.rows) {
    sig.push_back(int(r.terms.size()));
    for (const auto& t : r.terms) sig.push_back(t.point);
  }
  sig.push_back(int(p.metric.size()));
  for (const auto& b : p.metric)
    for (int a = 0; a < 4; ++a) sig.push_back(b.v[a]);
  return sig;
}

// The symbolic set-up in one place: which points are free, the eliminated auxiliary points, the
// normal matrix's pattern and its CHOLMOD analysis, which depend on each other in this order.
bool IpmSolver::setup(const ProjectionProblem& p) {
  std::vector<int> sig = structure_of(p);
  if (analysed_ && sig == signature_) return false;
  signature_ = std::move(sig);
  analysed_ = false;
  const int n = p.num_points();
  free_.assign(n, -1);
  shared_.assign(n, -1);
  nfree_ = 0;
  for (int i = 0; i < n; ++i)
    if (!p.fixed[i]) free_[i] = nfree_++;
  // a free point touched by exactly one element and no row is private to that element
  std::vector<int> uses(n, 0);
  for (const auto& e : p.elements)
    for (int a = 0; a < 4; ++a) uses[e.v[a]] += 1;
  for (const auto& r : p.rows)
    for (const auto& t : r.terms) uses[t.point] += 2;
  for (const auto& b : p.metric)  // a metric block couples its points like a row does
    for (const int v : b.v)
      if (v >= 0) uses[v] += 2;
  nshared_ = 0;
  for (int i = 0; i < n; ++i)
    if (free_[i] >= 0 && uses[i] != 1) shared_[i] = nshared_++;

  // lower-triangle pattern of 3x3 blocks
  std::vector<Eigen::Triplet<double>> trip;
  auto block = [&](int I, int J) {
    if (I < J) std::swap(I, J);
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r)
        if (I != J || r >= c) trip.emplace_back(3 * I + r, 3 * J + c, 0.0);
  };
  for (int i = 0; i < nshared_; ++i) block(i, i);
  local_.assign(p.elements.size(), ElemLocal{});
  for (size_t k = 0; k < p.elements.size(); ++k) {
    const auto& e = p.elements[k];
    ElemLocal& L = local_[k];
    for (int a = 0; a < 4; ++a) {
      const int v = e.v[a];
      if (free_[v] < 0) continue;
      if (shared_[v] >= 0)
        L.sh[L.nsh++] = a;
      else
        L.pv[L.npv++] = a;
    }
    for (int i = 0; i < L.nsh; ++i)
      for (int j = 0; j <= i; ++j) block(shared_[e.v[L.sh[i]]], shared_[e.v[L.sh[j]]]);
  }
  for (const auto& r : p.rows)
    for (const auto& t : r.terms)
      for (const auto& u : r.terms)
        if (free_[t.point] >= 0 && free_[u.point] >= 0) block(shared_[t.point], shared_[u.point]);
  for (const auto& b : p.metric)
    for (const int i : b.v)
      for (const int j : b.v)
        if (i >= 0 && j >= 0 && free_[i] >= 0 && free_[j] >= 0) block(shared_[i], shared_[j]);
  N_.resize(3 * nshared_, 3 * nshared_);
  N_.setFromTriplets(trip.begin(), trip.end());
  N_.makeCompressed();
  auto slot_of = [&](int row, int col) {
    const int* begin = N_.innerIndexPtr() + N_.outerIndexPtr()[col];
    const int* end = N_.innerIndexPtr() + N_.outerIndexPtr()[col + 1];
    return int(std::lower_bound(begin, end, row) - N_.innerIndexPtr());
  };
  // first slot of column c of block (I, J), I >= J: row 3I (or 3I + c on the diagonal)
  auto block_slots = [&](int I, int J, int* out) {
    for (int c = 0; c < 3; ++c) out[c] = slot_of(3 * I + (I == J ? c : 0), 3 * J + c);
  };
  for (size_t k = 0; k < p.elements.size(); ++k) {
    const auto& e = p.elements[k];
    ElemLocal& L = local_[k];
    for (int i = 0; i < L.nsh; ++i)
      for (int j = 0; j < L.nsh; ++j) {
        const int I = shared_[e.v[L.sh[i]]], J = shared_[e.v[L.sh[j]]];
        if (I >= J) block_slots(I, J, &L.slot[(i * 4 + j) * 3]);
      }
  }
  row_slot_.assign(p.rows.size(), {});
  for (size_t k = 0; k < p.rows.size(); ++k) {
    const auto& r = p.rows[k];
    const int m = int(r.terms.size());
    row_slot_[k].assign(size_t(3 * m * m), -1);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) {
        const int I = shared_[r.terms[i].point], J = shared_[r.terms[j].point];
        if (free_[r.terms[i].point] >= 0 && free_[r.terms[j].point] >= 0 && I >= J)
          block_slots(I, J, &row_slot_[k][size_t(3 * (i * m + j))]);
      }
  }
  metric_slot_.assign(p.metric.size(), {});
  for (size_t k = 0; k < p.metric.size(); ++k) {
    const auto& b = p.metric[k];
    metric_slot_[k].fill(-1);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        if (b.v[i] < 0 || b.v[j] < 0 || free_[b.v[i]] < 0 || free_[b.v[j]] < 0) continue;
        const int I = shared_[b.v[i]], J = shared_[b.v[j]];
        if (I >= J) block_slots(I, J, &metric_slot_[k][size_t((i * 4 + j) * 3)]);
      }
  }
  diag_slot_.resize(3 * nshared_);
  for (int u = 0; u < 3 * nshared_; ++u) diag_slot_[u] = slot_of(u, u);
  return true;
}

// The certificate's A^T z on the fixed points, relative to the largest single constraint's force.
void IpmSolver::certificate_forces(std::vector<double>& out) const {
  const ProjectionProblem& p = *prob_;
  Points f = Points::Zero(p.num_points(), 3);
  double scale = 0;
  for (size_t k = 0; k < p.elements.size(); ++k) {
    const ProjElement& e = p.elements[k];
    const Mat3 gF = element_adjoint(k, &up_[k].z, &lo_[k].z);
    for (int a = 0; a < 4; ++a) {
      const Vec3 g = gF * e.G.row(a).transpose();
      scale = std::max(scale, g.norm());
      if (p.fixed[e.v[a]]) f.row(e.v[a]) += g.transpose();
    }
  }
  for (const auto& sd : sides_)
    for (const auto& t : p.rows[sd.row].terms) {
      const Vec3 g = sd.z * sd.sign * t.coef;
      scale = std::max(scale, g.norm());
      if (p.fixed[t.point]) f.row(t.point) += g.transpose();
    }
  out.assign(size_t(p.num_points()), 0.0);
  if (scale > 0)
    for (int i = 0; i < p.num_points(); ++i) out[size_t(i)] = f.row(i).norm() / scale;
}

// Primal residuals of every cone and the dual residual rx = M (x - x*) - A^T z.
void IpmSolver::residuals(const Points& x) {
  const ProjectionProblem& p = *prob_;
  mdx_.setZero(3 * nfree_);
  for (int i = 0; i < p.num_points(); ++i)
    if (free_[i] >= 0) mdx_.segment<3>(3 * free_[i]) = p.mass[i] * (x.row(i) - p.target.row(i)).transpose();
  if (!p.metric.empty()) add_metric(displacement(x), mdx_);
  rx_ = mdx_;
  const long ne = long(p.elements.size());
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
  for (long k = 0; k < ne; ++k) {
    const auto& e = p.elements[k];
    const Mat3 F = F_of(e, x);
    if (e.upper) up_[k].rs = up_[k].s - (upper_map(F) + e.s_max * Mat6::Identity());
    if (e.lower) lo_[k].rs = lo_[k].s - (lower_map(e.frame, F) - e.s_min * Mat3::Identity());
    gF_[k] = element_adjoint(k, &up_[k].z, &lo_[k].z);
  }
  for (long k = 0; k < ne; ++k) add_point_gradient(p.elements[k], gF_[k], -1.0, rx_);

  for (auto& sd : sides_) {
    const LinearRow& r = p.rows[sd.row];
    sd.rs = sd.s - (sd.sign * row_value(r, x) - sd.sign * sd.bound);
    for (const auto& t : r.terms)
      if (free_[t.point] >= 0) rx_.segment<3>(3 * free_[t.point]) -= sd.z * sd.sign * t.coef;
  }
}

// The normal matrix's part that no iteration changes: the shared points' masses and the metric.
void IpmSolver::assemble_base() {
  const ProjectionProblem& p = *prob_;
  base_.assign(size_t(N_.nonZeros()), 0.0);
  double* val = base_.data();
  for (int i = 0; i < p.num_points(); ++i)
    if (shared_[i] >= 0)
      for (int c = 0; c < 3; ++c) val[diag_slot_[3 * shared_[i] + c]] += p.mass[i];
  for (size_t k = 0; k < p.metric.size(); ++k) {
    const auto& b = p.metric[k];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        const int* s = &metric_slot_[k][size_t((i * 4 + j) * 3)];
        if (s[0] < 0) continue;
        const int I = shared_[b.v[i]], J = shared_[b.v[j]];
        for (int c = 0; c < 3; ++c)
          for (int rr = (I == J ? c : 0); rr < 3; ++rr) val[s[c] + rr - (I == J ? c : 0)] += b.K(3 * i + rr, 3 * j + c);
      }
  }
}

// Assembly of the normal matrix element by element into the analysed pattern, then its
// factorisation with the shifted retries; one function so that a retry reuses the assembly.
bool IpmSolver::assemble_and_factor() {
  const ProjectionProblem& p = *prob_;
  const long ne = long(p.elements.size());
  bool ok = true;
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne))) reduction(&& : ok)
  for (long k = 0; k < ne; ++k) {
    const auto& e = p.elements[k];
    const ElemLocal& L = local_[k];
    // K: the element's blocks in F-space (9x9, F vectorised column-major), column f = r + 3c the
    // image of E = e_r e_c^T, written as the outer products that E's one entry leaves:
    // upper 2 (P E C + B E^T B) = 2 (P_r C^c + B_c B^r) with Wi = [[P, B], [B^T, C]];
    // lower R (W sym(R^T E) W) = (R u w^T + R w u^T) / 2 with u = W R^r^T, w = W_c.
    Mat9 K = Mat9::Zero();
    // lower: U's columns are the u of each r, and R U, R W hold every R u and R w (once per element)
    Mat3 U, RU, RW;
    if (e.lower) {
      U = lo_[k].Wi * e.frame.transpose();
      RU = e.frame * U;
      RW = e.frame * lo_[k].Wi;
    }
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) {
        Mat3 col = Mat3::Zero();
        if (e.upper) {
          const Mat6& W = up_[k].Wi;
          col += 2.0 * (W.block<3, 1>(0, r) * W.block<1, 3>(3 + c, 3) + W.block<3, 1>(0, 3 + c) * W.block<1, 3>(r, 3));
        }
        if (e.lower) col += 0.5 * (RU.col(r) * lo_[k].Wi.col(c).transpose() + RW.col(c) * U.col(r).transpose());
        K.col(r + 3 * c) = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(col.data());
      }
    // Ne = T^T K T, T = G^T (x) I3 (vec F = T x): block (a, b) = sum_{c, d} G(a, c) G(b, d) K_cd
    Eigen::Matrix<double, 12, 9> Q;  // rows 3a..3a+2: sum_c G(a, c) K_c.
    for (int a = 0; a < 4; ++a)
      Q.middleRows<3>(3 * a) =
          e.G(a, 0) * K.middleRows<3>(0) + e.G(a, 1) * K.middleRows<3>(3) + e.G(a, 2) * K.middleRows<3>(6);
    Mat12 Ne;
    for (int b = 0; b < 4; ++b)
      Ne.middleCols<3>(3 * b) =
          e.G(b, 0) * Q.middleCols<3>(0) + e.G(b, 1) * Q.middleCols<3>(3) + e.G(b, 2) * Q.middleCols<3>(6);
    // eliminate private points: Nc = N_ss - N_sp (N_pp + M_p)^-1 N_ps
    MatS Nss(3 * L.nsh, 3 * L.nsh), Npp(3 * L.npv, 3 * L.npv), Nps(3 * L.npv, 3 * L.nsh);
    for (int i = 0; i < L.nsh; ++i)
      for (int j = 0; j < L.nsh; ++j) Nss.block<3, 3>(3 * i, 3 * j) = Ne.block<3, 3>(3 * L.sh[i], 3 * L.sh[j]);
    for (int i = 0; i < L.npv; ++i) {
      for (int j = 0; j < L.npv; ++j) Npp.block<3, 3>(3 * i, 3 * j) = Ne.block<3, 3>(3 * L.pv[i], 3 * L.pv[j]);
      for (int j = 0; j < L.nsh; ++j) Nps.block<3, 3>(3 * i, 3 * j) = Ne.block<3, 3>(3 * L.pv[i], 3 * L.sh[j]);
      Npp.block<3, 3>(3 * i, 3 * i).diagonal().array() += p.mass[e.v[L.pv[i]]];
    }
    if (L.npv > 0) {
      Ppv_[k].compute(Npp);
      if (Ppv_[k].info() != Eigen::Success) ok = false;
      // (lazyProduct: coefficient loops, as for fixed sizes; a product of these dynamic sizes
      // would otherwise go through Eigen's blocked GEMM, whose packing costs more than the sums)
      if (L.nsh > 0) {
        const MatS Y = Ppv_[k].solve(Nps);
        Nss -= Nps.transpose().lazyProduct(Y);
      }
    }
    Nc_[k] = Nss;
    Nps_[k] = Nps;
  }
  if (!ok) return false;
  double* val = N_.valuePtr();
  std::copy(base_.begin(), base_.end(), val);
  for (size_t k = 0; k < p.elements.size(); ++k) {
    const ElemLocal& L = local_[k];
    const auto& e = p.elements[k];
    const MatS& Nc = Nc_[k];
    for (int i = 0; i < L.nsh; ++i)
      for (int j = 0; j < L.nsh; ++j) {
        const int I = shared_[e.v[L.sh[i]]], J = shared_[e.v[L.sh[j]]];
        if (I < J) continue;
        const int* s = &L.slot[(i * 4 + j) * 3];
        for (int c = 0; c < 3; ++c)
          for (int r = (I == J ? c : 0); r < 3; ++r) val[s[c] + r - (I == J ? c : 0)] += Nc(3 * i + r, 3 * j + c);
      }
  }
  for (const auto& sd : sides_) {
    const LinearRow& r = p.rows[sd.row];
    const double h = sd.z / sd.s;
    const int m = int(r.terms.size());
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) {
        const int* s = &row_slot_[sd.row][size_t(3 * (i * m + j))];
        if (s[0] < 0) continue;
        const int I = shared_[r.terms[i].point], J = shared_[r.terms[j].point];
        const Mat3 B = h * r.terms[i].coef * r.terms[j].coef.transpose();
        for (int c = 0; c < 3; ++c)
          for (int rr = (I == J ? c : 0); rr < 3; ++rr) val[s[c] + rr - (I == J ? c : 0)] += B(rr, c);
      }
  }
  if (nshared_ == 0) {  // every free point is private to its element
    analysed_ = true;
    return true;
  }
  if (!analysed_) {
    // Nested dissection (METIS) for large normal matrices, CHOLMOD's default below (AMD, and
    // METIS only where AMD's factor is very dense): on an 18,432-triangle sheet (28,221 unknowns)
    // METIS leaves 1.52M nonzeros in L against AMD's 1.67M (flops 2.25e8 against 2.82e8, 95 against
    // 100 ms per ipm iteration); on 8,192 triangles (12,669 unknowns) 628k against 616k, and on
    // collision zones of stacked layers it was slower.
    auto& cm = llt_.cholmod();
    const bool nd = N_.rows() >= kNestedDissectionUnknowns;
    cm.nmethods = nd ? 1 : 0;
    cm.method[0].ordering = nd ? CHOLMOD_METIS : CHOLMOD_GIVEN;  // (CHOLMOD's default list starts with GIVEN)
    with_serial_library([&] { llt_.analyzePattern(N_); });
    analysed_ = true;
  }
  const auto tf = Clock::now();
  shift_ = 0;
  with_serial_library([&] { llt_.factorize(N_); });
  if (llt_.info() != Eigen::Success) {
    // Rows and cones close to their boundary weigh up to about 1e16 times the masses, and the
    // rounding of such sums can leave the assembled matrix indefinite. A shift of the diagonal far
    // below those weights restores a factorisation; the direction it gives is slightly off, which
    // the iteration absorbs (its residuals are computed afresh from the iterate every time).
    double dmax = 0;
    for (int u = 0; u < 3 * nshared_; ++u) dmax = std::max(dmax, val[diag_slot_[u]]);
    double shifted = 0;
    for (const double rel : {1e-12, 1e-10, 1e-8}) {
      for (int u = 0; u < 3 * nshared_; ++u) val[diag_slot_[u]] += (rel - shifted) * dmax;
      shifted = rel;
      with_serial_library([&] { llt_.factorize(N_); });
      if (llt_.info() == Eigen::Success) {
        ++shifts_;
        shift_ = rel * dmax;
        break;
      }
    }
  }
  ph_.factor += seconds_since(tf);
  return llt_.info() == Eigen::Success;
}

// Saved duals: the structure's fingerprint and element count, then per element its upper and lower
// dual blocks (36 and 9 values). Rows' duals always start cold (below), so they are not kept.
std::vector<double> IpmSolver::save_duals() const {
  if (restore_pending_) return pending_;  // no solve since restore_duals: the caller's, unchanged
  if (!warm_ok_ || !prob_) return {};
  std::vector<double> d = {fingerprint(signature_), double(up_.size())};
  d.reserve(2 + 45 * up_.size());
  for (size_t k = 0; k < up_.size(); ++k) {
    d.insert(d.end(), up_[k].z.data(), up_[k].z.data() + 36);
    d.insert(d.end(), lo_[k].z.data(), lo_[k].z.data() + 9);
  }
  return d;
}

bool IpmSolver::load_duals(const std::vector<double>& d) {
  if (d.size() != 2 + 45 * up_.size() || d[0] != fingerprint(signature_) || d[1] != double(up_.size())) return false;
  size_t i = 2;
  for (size_t k = 0; k < up_.size(); ++k) {
    std::copy_n(d.begin() + long(i), 36, up_[k].z.data());
    std::copy_n(d.begin() + long(i) + 36, 9, lo_[k].z.data());
    i += 45;
  }
  return true;
}

// Refinement steps after a shifted factorisation (each one sparse product and one solve), and in
// the end game (solve_refined: each one pass over the elements and one solve).
constexpr int kRefinements = 4;

void IpmSolver::apply_normal(const Eigen::VectorXd& dx, Eigen::VectorXd& out) {
  const ProjectionProblem& p = *prob_;
  out.setZero(3 * nfree_);
  for (int i = 0; i < p.num_points(); ++i)
    if (free_[i] >= 0) out.segment<3>(3 * free_[i]) = p.mass[i] * dx.segment<3>(3 * free_[i]);
  add_metric(dx, out);
  const long ne = long(p.elements.size());
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
  for (long k = 0; k < ne; ++k) {
    const auto& e = p.elements[k];
    const Mat3 dF = dF_of(e, dx);
    Mat3 g = Mat3::Zero();
    if (e.upper) {
      // upper_adjoint(Wi upper_map(dF) Wi) = 2 (P dF C + B dF^T B), Wi = [[P, B], [B^T, C]]
      const Mat6& W = up_[k].Wi;
      g += 2.0 * (W.topLeftCorner<3, 3>() * dF * W.bottomRightCorner<3, 3>() +
                  W.topRightCorner<3, 3>() * dF.transpose() * W.topRightCorner<3, 3>());
    }
    if (e.lower) g += lower_adjoint(e.frame, lo_[k].Wi * lower_map(e.frame, dF) * lo_[k].Wi);
    gF_[k] = g;
  }
  for (long k = 0; k < ne; ++k) add_point_gradient(p.elements[k], gF_[k], 1.0, out);
  for (const auto& sd : sides_) {
    const double y = sd.z / sd.s * sd.sign * row_delta(p.rows[sd.row], dx);
    for (const auto& t : p.rows[sd.row].terms)
      if (free_[t.point] >= 0) out.segment<3>(3 * free_[t.point]) += y * sd.sign * t.coef;
  }
}

void IpmSolver::solve_refined(const Eigen::VectorXd& rhs, Eigen::VectorXd& dx) {
  solve_direction(rhs, dx);
  if (!refine_) return;
  // Near the optimum the condensed matrix carries weights up to ~1e16 times the masses, and its
  // assembly (the auxiliary points' Schur complements above all) loses the digits that the dual
  // residual needs: a full step that should zero it left 1e-5. Refining against the operator
  // applied element by element, the form the dual direction uses, restores them.
  Eigen::VectorXd r, d, y;
  double last = std::numeric_limits<double>::infinity();
  for (int k = 0; k < kRefinements; ++k) {
    apply_normal(dx, y);
    r = rhs - y;
    const double size = r.norm();
    if (!(size < 0.5 * last)) break;
    last = size;
    solve_direction(r, d);
    dx += d;
  }
}

// Solves (M + A^T H A) dx = rhs (rhs over all free unknowns) through the condensed system.
void IpmSolver::solve_direction(const Eigen::VectorXd& rhs, Eigen::VectorXd& dx) {
  const ProjectionProblem& p = *prob_;
  Eigen::VectorXd rs(3 * nshared_);
  for (int i = 0; i < p.num_points(); ++i)
    if (shared_[i] >= 0) rs.segment<3>(3 * shared_[i]) = rhs.segment<3>(3 * free_[i]);
  // the private points' share of the condensed right-hand side: formed per element in parallel,
  // added in element order (the same sum with any number of threads)
  const long ne = long(p.elements.size());
  elim_.resize(size_t(ne));
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
  for (long k = 0; k < ne; ++k) {
    const ElemLocal& L = local_[k];
    if (L.npv == 0 || L.nsh == 0) continue;
    const auto& e = p.elements[k];
    VecS rp(3 * L.npv);
    for (int i = 0; i < L.npv; ++i) rp.segment<3>(3 * i) = rhs.segment<3>(3 * free_[e.v[L.pv[i]]]);
    const VecS y = Ppv_[k].solve(rp);
    elim_[k] = Nps_[k].transpose().lazyProduct(y);
  }
  for (long k = 0; k < ne; ++k) {
    const ElemLocal& L = local_[k];
    if (L.npv == 0 || L.nsh == 0) continue;
    const auto& e = p.elements[k];
    for (int j = 0; j < L.nsh; ++j) rs.segment<3>(3 * shared_[e.v[L.sh[j]]]) -= elim_[k].segment<3>(3 * j);
  }
  Eigen::VectorXd ds;
  if (nshared_ > 0) with_serial_library([&] { ds = llt_.solve(rs); });
  if (nshared_ > 0 && shift_ > 0) {
    // The factor is of N + shift I: iterative refinement against N itself (the shifted diagonal
    // minus the shift) recovers N's direction. Without it, one shifted factorisation near the
    // optimum (24 x 24 sheet, one corner stretched 30% at [0.95, 1.05]) raised the dual residual
    // from 7e-8 to 2e-5, and the solve ended in scaling failures 25 iterations later.
    const auto N = N_.selfadjointView<Eigen::Lower>();
    double last = std::numeric_limits<double>::infinity();
    for (int k = 0; k < kRefinements; ++k) {
      const Eigen::VectorXd r = rs - (N * ds - shift_ * ds);
      const double size = r.norm();
      if (!(size < last)) break;
      last = size;
      Eigen::VectorXd d;
      with_serial_library([&] { d = llt_.solve(r); });
      ds += d;
    }
  }
  dx.setZero(3 * nfree_);
  for (int i = 0; i < p.num_points(); ++i)
    if (shared_[i] >= 0) dx.segment<3>(3 * free_[i]) = ds.segment<3>(3 * shared_[i]);
      // private points belong to one element each: back-substitution in parallel
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
  for (long k = 0; k < ne; ++k) {
    const ElemLocal& L = local_[k];
    if (L.npv == 0) continue;
    const auto& e = p.elements[k];
    VecS rp(3 * L.npv), xs(3 * L.nsh);
    for (int i = 0; i < L.npv; ++i) rp.segment<3>(3 * i) = rhs.segment<3>(3 * free_[e.v[L.pv[i]]]);
    for (int j = 0; j < L.nsh; ++j) xs.segment<3>(3 * j) = dx.segment<3>(3 * free_[e.v[L.sh[j]]]);
    if (L.nsh > 0) rp -= Nps_[k].lazyProduct(xs);
    const VecS xp = Ppv_[k].solve(rp);
    for (int i = 0; i < L.npv; ++i) dx.segment<3>(3 * free_[e.v[L.pv[i]]]) = xp.segment<3>(3 * i);
  }
}

// The constants of solve(), each with its reason.
// Divisions by a norm that may vanish are guarded by this (it only keeps 0 / 0 out).
constexpr double kTiny = 1e-300;
// Warm start: slacks at least this far inside the cone at the given positions, and duals lifted by
// this share of the cold start's floor (measured: 30% fewer iterations per step on the hanging cloth).
constexpr double kWarmSlack = 1e-3, kWarmDualLift = 1e-2;
// Warm start: no block's least slack times least dual below this share of the mean complementarity.
constexpr double kWarmCentre = 1e-2;
// Cold start: an element's dual is this multiple of its violation, at least the floor, times
// m / |G|^2 (measured on Fig. 4 and the hanging cloth: 25% fewer iterations than a start at 1).
constexpr double kDualPerViolation = 100.0, kDualFloor = 0.1;
// Cold start: slacks shifted to this share of the limit inside the cone (and at least this share
// of a lower limit near 0), far enough from the boundary that the first steps are long.
constexpr double kColdSlack = 0.5, kLowerSlackFloor = 0.1;
// A row side's slack and dual start this share of the problem's diameter inside.
constexpr double kRowStart = 1e-2;
// Infeasible: a certificate below kCertificate; or below kStalledCertificate while the primal
// residual fell by less than 1 - kStallProgress over kStallWindow iterations (see the comment at
// the test).
constexpr double kCertificate = 1e-6, kStalledCertificate = 1e-3, kStallProgress = 0.9;
constexpr int kStallWindow = 10;
// An infeasible problem names the elements that carry at least this share of the largest dual.
constexpr double kOffendingShare = 1e-2;
// The step goes this share of the way to the cone's boundary (the usual interior-point margin).
constexpr double kStepFraction = 0.99;
// A numerical failure: this many steps in a row shorter than kVanishedStep; the message adds
// "looks infeasible" when the best certificate was below kLooksInfeasible.
constexpr double kVanishedStep = 1e-8, kLooksInfeasible = 1e-2;
// Halvings of one step whose next iterate cannot be scaled, before the solve gives up (1/256 of it).
constexpr int kMaxHalvings = 8;
constexpr int kVanishedSteps = 5;
// Directions are refined once the gap is within this multiple of the tolerance (the end game)
// while the dual residual is not yet within it, and after a shifted factorisation.
constexpr double kRefineGap = 100.0;

// One iteration's phases (residuals, infeasibility test, scaling, factorisation, predictor,
// corrector, update) share the iterate, the cones and the running measures of progress, so the
// whole solve stays one function of about 300 lines; each phase is a block with its own comment.
SolveReport IpmSolver::run(const ProjectionProblem& p, Points& x, bool warm, double tol, bool resume) {
  const auto t0 = Clock::now();
  SolveReport rep;
  rep.solver = name();
  validate(p);
  resume = resume && resumable_ && warm_ok_ && prob_ == &p && !restore_pending_ && x.rows() == p.num_points();
  resumable_ = false;
  prob_ = &p;
  if (!warm || x.rows() != p.num_points()) x = p.target;
  for (int i = 0; i < p.num_points(); ++i)
    if (p.fixed[i]) x.row(i) = p.target.row(i);

  shifts_ = 0;
  ph_ = SolvePhases{};
  int shortened = 0;
  auto finish = [&](SolveStatus st, std::string msg) {
    rep.numerics.shifted = shifts_;
    rep.numerics.shortened = shortened;
    // assemble was timed with the factorisation inside it, directions with the solves
    ph_.assemble -= ph_.factor;
    ph_.directions -= ph_.solves;
    ph_.total = seconds_since(t0);
    rep.phases = ph_;
    rep.status = st;
    rep.message = std::move(msg);
    record_result(rep, p, x);
    rep.wall_s = seconds_since(t0);
    return rep;
  };

  // an element whose points are all fixed cannot be changed: check it exactly
  for (size_t k = 0; k < p.elements.size(); ++k) {
    const auto& e = p.elements[k];
    if (std::all_of(e.v.begin(), e.v.end(), [&](int v) { return p.fixed[v] != 0; })) {
      const Mat3 F = F_of(e, x);
      const double up = e.upper ? Eigen::JacobiSVD<Mat3>(F).singularValues()[0] - e.s_max : 0.0;
      const Mat3 Ls = lower_map(e.frame, F);
      const double low = e.lower ? e.s_min - Eigen::SelfAdjointEigenSolver<Mat3>(Ls).eigenvalues()[0] : 0.0;
      if (std::max(up, low) > settings_.tolerance) rep.offending.push_back(int(k));
    }
  }
  if (!rep.offending.empty())
    return finish(SolveStatus::Infeasible,
                  std::to_string(rep.offending.size()) + " element(s) with every point fixed are outside their limits");
  if (std::all_of(p.fixed.begin(), p.fixed.end(), [](char f) { return f != 0; })) {
    // nothing can move: the exact check above decides (rows too)
    const ProblemCheck c = check_problem(p, x);
    if (c.max_row_violation > settings_.tolerance)
      return finish(SolveStatus::Infeasible, "a linear row between fixed points is violated");
    return finish(SolveStatus::Optimal, "");
  }

  bool rebuilt;
  {
    const auto ts = Clock::now();
    rebuilt = setup(p);
    assemble_base();  // (the masses and the metric may change where the structure does not)
    ph_.setup += seconds_since(ts);
  }
  // Warm start (a later Kovalsky round): the previous solve's duals, which the solver still holds,
  // lifted by wz of the cold start's floor, and slacks at least wth inside S(x) at the given
  // (feasible) positions. Measured: 30% fewer iterations per step on the hanging cloth (18.6 to
  // 13.0), 13% on Fig. 4's three rounds; the cold start's shift of s_max / 2 would throw the
  // feasible point away.
  const double wth = kWarmSlack, wz = kWarmDualLift;
  bool duals_ok = warm_ok_ && !rebuilt;
  warm_ok_ = false;
  resume = resume && !rebuilt;
  const size_t ne = p.elements.size();
  up_.resize(ne);
  lo_.resize(ne);
  Nc_.resize(ne);
  Nps_.resize(ne);
  Ppv_.resize(ne);
  gF_.resize(ne);
  if (!resume) {
    sides_.clear();
    for (size_t k = 0; k < p.rows.size(); ++k) {
      if (std::isfinite(p.rows[k].lo)) sides_.push_back({int(k), 1.0, p.rows[k].lo, 0, 0, 0, 0, 0, 0});
      if (std::isfinite(p.rows[k].hi)) sides_.push_back({int(k), -1.0, p.rows[k].hi, 0, 0, 0, 0, 0, 0});
    }
  }
  if (restore_pending_) {  // the caller's duals, not what this solver holds
    duals_ok = load_duals(pending_);
    pending_.clear();
    restore_pending_ = false;
  }
  const bool warm_start = warm && duals_ok;
  int cone_degree = 0;
  for (const auto& e : p.elements) cone_degree += (e.upper ? 6 : 0) + (e.lower ? 3 : 0);
  const int degree = cone_degree + int(sides_.size());

  double diam = (p.target.colwise().maxCoeff() - p.target.colwise().minCoeff()).norm();
  if (!(diam > 0)) diam = 1.0;
  double mass_free = 0;
  for (int i = 0; i < p.num_points(); ++i)
    if (!p.fixed[i]) mass_free += p.mass[i];
      // initial slacks: S(x0) shifted into the interior; duals a multiple of the identity
#pragma omp parallel for schedule(static) if (!resume && parallel_loop(std::size_t(ne)))
  for (long k = 0; k < long(resume ? 0 : ne); ++k) {
    const auto& e = p.elements[k];
    const Mat3 F = F_of(e, x);
    double m = 0;
    for (int a = 0; a < 4; ++a) m += p.mass[e.v[a]];
    // The dual of an active element balances m |dx| against |G| with |dx| about its violation v
    // times its size 1 / |G|: z ~ v m / |G|^2. Start there (constants measured on the paper's
    // Fig. 4 and the hanging cloth: 100 v, at least 0.1, took 25% fewer iterations than 1), not at
    // 1, which is many orders of magnitude off for light, fine meshes.
    const Vec3 sv = Eigen::JacobiSVD<Mat3>(F).singularValues();
    const double v = std::max({0.0, e.upper ? sv[0] - e.s_max : 0.0, e.lower ? e.s_min - sv[2] : 0.0});
    const double zeta =
        std::max(kDualPerViolation * v, kDualFloor) * std::max(m / std::max(e.G.squaredNorm(), kTiny), kTiny);
    const double zbase = kDualFloor * std::max(m / std::max(e.G.squaredNorm(), kTiny), kTiny);
    if (e.upper) {
      Mat6 S = upper_map(F) + e.s_max * Mat6::Identity();
      // [[0, F], [F^T, 0]] has the eigenvalues +-sigma_i(F), so S's least is s_max - sigma_max
      const double lmin = e.s_max - sv[0];
      if (warm_start) {
        S.diagonal().array() += std::max(0.0, wth - lmin);
        up_[k].z.diagonal().array() += wz * zbase;
      } else {
        S.diagonal().array() += std::max(0.0, kColdSlack * e.s_max - lmin);
        up_[k].z = zeta * Mat6::Identity();
      }
      up_[k].s = S;
    }
    if (e.lower) {
      Mat3 S = lower_map(e.frame, F) - e.s_min * Mat3::Identity();
      Vec3 ev;
      if (!small::sym_eigenvalues<3>(S, ev))  // only where its QR steps did not converge
        ev = Eigen::SelfAdjointEigenSolver<Mat3>(S, Eigen::EigenvaluesOnly).eigenvalues();
      const double lmin = ev[0];
      if (warm_start) {
        S.diagonal().array() += std::max(0.0, wth - lmin);
        lo_[k].z.diagonal().array() += wz * zbase;
      } else {
        S.diagonal().array() += std::max(0.0, kColdSlack * std::max(e.s_min, kLowerSlackFloor) - lmin);
        lo_[k].z = zeta * Mat3::Identity();
      }
      lo_[k].s = S;
    }
  }
  // A warm start keeps the last solve's duals, but an element that was slack there and is
  // violated here starts with a slack at wth and a dual near 0: its products sit orders of
  // magnitude below the mean (4e-11 against 4e-8 on the heavy sheet of issue 18), and the first
  // steps stop at 1% of the way. Such blocks get their dual lifted to kWarmCentre of the mean
  // complementarity over their least slack. Measured (2,048 triangles, global, 40 steps): ipm
  // iterations 426 -> 403 at 500 times the density, 502 -> 464 at [0.999, 1.001].
  if (warm_start && !resume) {
    part_a_.assign(ne, 0.0);
    for (size_t k = 0; k < ne; ++k) {
      if (p.elements[k].upper) part_a_[k] += up_[k].s.cwiseProduct(up_[k].z).sum();
      if (p.elements[k].lower) part_a_[k] += lo_[k].s.cwiseProduct(lo_[k].z).sum();
    }
    const double floor = kWarmCentre * ordered_sum(part_a_) / std::max(cone_degree, 1);
    auto centre = [floor](auto& c) {
      constexpr int K = std::decay_t<decltype(c.s)>::RowsAtCompileTime;
      Eigen::Matrix<double, K, 1> es, ez;
      if (!small::sym_eigenvalues<K>(c.s, es) || !small::sym_eigenvalues<K>(c.z, ez) || !(es[0] > 0)) return;
      if (es[0] * ez[0] < floor) c.z.diagonal().array() += floor / es[0];
    };
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
    for (long k = 0; k < long(ne); ++k) {
      if (p.elements[k].upper) centre(up_[k]);
      if (p.elements[k].lower) centre(lo_[k]);
    }
  }
  for (auto& sd : sides_) {
    if (resume) break;
    const LinearRow& r = p.rows[sd.row];
    double a2 = 0, m = 0;
    for (const auto& t : r.terms) {
      a2 += t.coef.squaredNorm();
      m += p.mass[t.point];
    }
    sd.s = std::max(sd.sign * row_value(r, x) - sd.sign * sd.bound, 0.0) + kRowStart * diam;
    sd.z = std::max(m * kRowStart * diam / std::max(a2, kTiny), kTiny);
  }
  // The gap is relative to the objective, or to this floor when the projection moves almost
  // nothing: the energy of moving all free mass by one element length (1 / |G| per element, RMS).
  // With tolerance 1e-8 the objective is then exact to 1e-8 of that, and the positions to about
  // 1e-4 of an element.
  double g2 = 0;
  for (const auto& e : p.elements) g2 += e.G.squaredNorm() / 3.0;
  const double ell = p.elements.empty() ? diam : std::sqrt(double(p.elements.size()) / std::max(g2, kTiny));
  const double f_floor = 0.5 * mass_free * ell * ell;

  Eigen::VectorXd rhs, dx;
  const int maxit = settings_.max_iterations;
  int it = 0;
  double best_pcert = std::numeric_limits<double>::infinity();
  int stalls = 0;
  std::vector<double> pres_hist;  // the primal residual at every iteration
  // The last step's length, and how many times in a row it was halved. A block within rounding of
  // its cone's boundary (a limit met with equality where the zone is large, sigma ratios near
  // 1e16 in the normal equations) can pass the step's Cholesky test and still fail the next
  // iterate's scaling; half the step back along the same direction keeps it inside. Before
  // (issue 17): "scaling failed" ended the solve, and a zone above the rescue size failed the step.
  double last_alpha = 0;
  int halved = 0;
  auto retreat = [&](double d) {  // moves the iterate by d times the last step's direction
    for (int i = 0; i < p.num_points(); ++i)
      if (free_[i] >= 0) x.row(i) += d * dx.segment<3>(3 * free_[i]).transpose();
    for (size_t k = 0; k < ne; ++k) {
      if (p.elements[k].upper) {
        up_[k].s += d * up_[k].ds;
        up_[k].z += d * up_[k].dz;
      }
      if (p.elements[k].lower) {
        lo_[k].s += d * lo_[k].ds;
        lo_[k].z += d * lo_[k].dz;
      }
    }
    for (auto& sd : sides_) {
      sd.s += d * sd.ds;
      sd.z += d * sd.dz;
    }
  };
  auto shorten = [&]() {
    if (!(last_alpha > 0) || halved >= kMaxHalvings) return false;
    retreat(-0.5 * last_alpha);
    last_alpha *= 0.5;
    ++halved;
    ++shortened;
    return true;
  };
  for (;; ++it) {
    check_stop();
    auto tA = Clock::now();
    residuals(x);
    ph_.residuals += seconds_since(tA);
    // measures of progress
    part_a_.assign(ne, 0.0);
    part_b_.assign(ne, 0.0);
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
    for (long k = 0; k < long(ne); ++k) {
      const auto& e = p.elements[k];
      if (e.upper) {
        part_a_[k] += (up_[k].s.cwiseProduct(up_[k].z)).sum();
        part_b_[k] += up_[k].rs.squaredNorm();
      }
      if (e.lower) {
        part_a_[k] += (lo_[k].s.cwiseProduct(lo_[k].z)).sum();
        part_b_[k] += lo_[k].rs.squaredNorm();
      }
    }
    double gap = ordered_sum(part_a_), pres2 = ordered_sum(part_b_);
    for (const auto& sd : sides_) {
      gap += sd.s * sd.z;
      pres2 += (sd.rs / diam) * (sd.rs / diam);
    }
    const double pres = std::sqrt(pres2);
    pres_hist.push_back(pres);
    // dual residual relative to the two terms that must cancel (residuals() left the objective's
    // gradient in mdx_)
    const Eigen::VectorXd& mdx = mdx_;
    const double dscale = std::max({mdx.norm(), (mdx - rx_).norm(), kTiny});
    const double dres = rx_.norm() / dscale;

    // (half of d^T (M + K) d with the gradient at hand: the metric's blocks are not read again)
    const double fobj = 0.5 * displacement(x).dot(mdx);
    const double rgap = gap / std::max(fobj, f_floor);
    {
      tA = Clock::now();
      const ProblemCheck c = check_problem(p, x, false);
      ph_.check += seconds_since(tA);
      TracePoint tp{seconds_since(t0), c.max_violation, c.flipped, 2.0 * fobj, pres, dres, rgap, 0};
      rep.trace.push_back(tp);
      if (settings_.verbose)
        std::fprintf(stderr, "ipm %3d  pres %.2e  dres %.2e  gap %.2e  viol %.2e  flipped %d  obj %.9g\n", it, pres,
                     dres, rgap, c.max_violation, c.flipped, 2.0 * fobj);
    }
    rep.iterations = it;
    if (pres <= tol && dres <= tol && rgap <= tol) {
      warm_ok_ = true;
      resumable_ = true;
      return finish(SolveStatus::Optimal, "");
    }
    // certificate of primal infeasibility: z >= 0 with A^T z ~ 0 and <C, z> < 0
    {
      Eigen::VectorXd atz = mdx - rx_;
      part_a_.assign(ne, 0.0);
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
      for (long k = 0; k < long(ne); ++k) {
        double& cz = part_a_[k];
        const auto& e = p.elements[k];
        Mat3 Ff = Mat3::Zero();
        for (int a = 0; a < 4; ++a)
          if (p.fixed[e.v[a]]) Ff += p.target.row(e.v[a]).transpose() * e.G.row(a);
        if (e.upper) {
          cz += (up_[k].z.cwiseProduct(upper_map(Ff) + e.s_max * Mat6::Identity())).sum();
        }
        if (e.lower) {
          cz += (lo_[k].z.cwiseProduct(lower_map(e.frame, Ff) - e.s_min * Mat3::Identity())).sum();
        }
      }
      double cz = ordered_sum(part_a_);
      for (const auto& sd : sides_) {
        double fixed_part = 0;
        for (const auto& t : p.rows[sd.row].terms)
          if (p.fixed[t.point]) fixed_part += t.coef.dot(p.target.row(t.point).transpose());
        cz += sd.z * (sd.sign * fixed_part - sd.sign * sd.bound);
      }
      if (cz < 0) {
        // -<C, z> carries the fixed points' absolute positions, so measure A^T z against the
        // size of the coordinates too: a mesh far from the origin is not thereby infeasible
        const double pcert = atz.norm() * (diam + p.target.cwiseAbs().maxCoeff()) / -cz;
        best_pcert = std::min(best_pcert, pcert);
        // Also infeasible: a certificate below 1e-3 that does not reach 1e-6 while the primal
        // residual falls by less than 10% over 10 iterations: the duals grow without bound and
        // the iterate goes nowhere (the collision zones of layers pressed into a fold, which
        // otherwise ran all 100 iterations, their certificate between 1e-6 and 1e-4 from
        // iteration 35 on).
        const bool stalled = it >= kStallWindow && pres > kStallProgress * pres_hist[size_t(it - kStallWindow)];
        if ((pcert < kCertificate || (stalled && pcert < kStalledCertificate)) && pres > tol) {
          // the certificate's support: elements carrying a sizeable share of z
          std::vector<std::pair<double, int>> w;
          double zmax = 0;
          for (size_t k = 0; k < ne; ++k) {
            const double zk =
                (p.elements[k].upper ? up_[k].z.norm() : 0.0) + (p.elements[k].lower ? lo_[k].z.norm() : 0.0);
            zmax = std::max(zmax, zk);
            w.push_back({zk, int(k)});
          }
          for (const auto& [zk, k] : w)
            if (zk >= kOffendingShare * zmax) rep.offending.push_back(k);
          certificate_forces(rep.certificate_force);
          char residual[32];
          std::snprintf(residual, sizeof residual, "%.2g", pcert);
          return finish(SolveStatus::Infeasible,
                        "the constraints cannot all be met (certified to a relative residual of " +
                            std::string(residual) + "); " + std::to_string(rep.offending.size()) +
                            " element(s) involved");
        }
      }
    }
    if (it >= maxit)
      return finish(SolveStatus::IterationLimit, "no convergence in " + std::to_string(maxit) + " iterations");

    // scaling and normal equations
    tA = Clock::now();
    bool ok = true;
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne))) reduction(&& : ok)
    for (long k = 0; k < long(ne); ++k) {
      if (p.elements[k].upper) ok = up_[k].scale() && ok;
      if (p.elements[k].lower) ok = lo_[k].scale() && ok;
    }
    ph_.scale += seconds_since(tA);
    if (!ok && shorten()) continue;
    if (!ok)
      return finish(SolveStatus::NumericalFailure,
                    "scaling failed at iteration " + std::to_string(it) +
                        (halved > 0 ? " (after halving the step " + std::to_string(halved) + " times)" : ""));
    tA = Clock::now();
    ok = assemble_and_factor();
    ph_.assemble += seconds_since(tA);
    if (!ok && shorten()) continue;
    if (!ok) return finish(SolveStatus::NumericalFailure, "factorisation failed at iteration " + std::to_string(it));
    halved = 0;
    refine_ = shift_ > 0 || (rgap <= kRefineGap * tol && dres > tol);
    const double mu = gap / std::max(degree, 1);

    const double cap = 1.0 / kStepFraction;  // a step of kStepFraction of this is a full step
    auto solve_with_D = [&](bool corrector_pass) {
      // rhs = -rx + A^T H (D + rs)
      rhs = -rx_;
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
      for (long k = 0; k < long(ne); ++k) {
        const auto& e = p.elements[k];
        Mat3 g = Mat3::Zero();
        if (e.upper) g += 2.0 * up_[k].rhs_corner();  // upper_adjoint of the whole term
        if (e.lower) g += lower_adjoint(e.frame, lo_[k].rhs_term());
        gF_[k] = g;
      }
      for (size_t k = 0; k < ne; ++k) add_point_gradient(p.elements[k], gF_[k], 1.0, rhs);
      for (const auto& sd : sides_) {
        const double y = sd.z / sd.s * (sd.D + sd.rs);
        for (const auto& t : p.rows[sd.row].terms)
          if (free_[t.point] >= 0) rhs.segment<3>(3 * free_[t.point]) += y * sd.sign * t.coef;
      }
      auto tB = Clock::now();
      solve_refined(rhs, dx);
      ph_.solves += seconds_since(tB);
      double step = cap;
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne))) reduction(min : step)
      for (long k = 0; k < long(ne); ++k) {
        const auto& e = p.elements[k];
        const Mat3 dF = dF_of(e, dx);
        if (e.upper) {
          auto& c = up_[k];
          c.ds = upper_map(dF) - c.rs;
          if (corrector_pass)
            c.dual_direction();
          else
            c.scaled_direction();
          step = std::min(step, c.max_step(std::min(step, cap)));  // a thread's copy starts at +inf
        }
        if (e.lower) {
          auto& c = lo_[k];
          c.ds = lower_map(e.frame, dF) - c.rs;
          if (corrector_pass)
            c.dual_direction();
          else
            c.scaled_direction();
          step = std::min(step, c.max_step(std::min(step, cap)));  // a thread's copy starts at +inf
        }
      }
      for (auto& sd : sides_) {
        sd.ds = sd.sign * row_delta(p.rows[sd.row], dx) - sd.rs;
        sd.dz = sd.z / sd.s * (sd.D - sd.ds);
        if (sd.ds < 0) step = std::min(step, -sd.s / sd.ds);
        if (sd.dz < 0) step = std::min(step, -sd.z / sd.dz);
      }
      return step;
    };
    // predictor: D = -s
    for (size_t k = 0; k < ne; ++k) {
      if (p.elements[k].upper) up_[k].predictor();
      if (p.elements[k].lower) lo_[k].predictor();
    }
    for (auto& sd : sides_) sd.D = -sd.s;
    tA = Clock::now();
    const double alpha_a = std::min(1.0, solve_with_D(false));
    part_a_.assign(ne, 0.0);
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
    for (long k = 0; k < long(ne); ++k) {
      if (p.elements[k].upper) part_a_[k] += up_[k].gap_after(alpha_a);
      if (p.elements[k].lower) part_a_[k] += lo_[k].gap_after(alpha_a);
    }
    double gap_a = ordered_sum(part_a_);
    for (const auto& sd : sides_) gap_a += (sd.s + alpha_a * sd.ds) * (sd.z + alpha_a * sd.dz);
    // Once the gap is within tolerance, the complementarity target stays where it is (sigma = 1):
    // pushing mu further down only worsens the normal matrix's conditioning, and the residuals
    // still fall by (1 - alpha) per step. Measured: a 24 x 24 sheet with one corner stretched 30%
    // at [0.95, 1.05] reached a gap of 1e-10 with the dual residual stuck at 1e-8 to 7e-8, then a
    // shifted factorisation raised it to 2e-5 and the solve failed; with this rule it ends optimal.
    const double sigma = rgap <= tol ? 1.0 : std::pow(std::clamp(gap_a / std::max(gap, kTiny), 0.0, 1.0), 3);
    // corrector
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
    for (long k = 0; k < long(ne); ++k) {
      if (p.elements[k].upper) up_[k].corrector(sigma * mu);
      if (p.elements[k].lower) lo_[k].corrector(sigma * mu);
    }
    for (auto& sd : sides_) {
      // scalar cone: lam = sqrt(s z), D = bs / z with bs = -s z - ds dz + sigma mu
      sd.D = (-sd.s * sd.z - sd.ds * sd.dz + sigma * mu) / sd.z;
    }
    const double alpha = std::min(1.0, kStepFraction * solve_with_D(true));
    ph_.directions += seconds_since(tA);
    if (settings_.verbose) std::fprintf(stderr, "      alpha_a %.3f sigma %.2e alpha %.3f\n", alpha_a, sigma, alpha);
    if (!dx.allFinite())
      return finish(SolveStatus::NumericalFailure, "non-finite direction at iteration " + std::to_string(it));
    for (int i = 0; i < p.num_points(); ++i)
      if (free_[i] >= 0) x.row(i) += alpha * dx.segment<3>(3 * free_[i]).transpose();
#pragma omp parallel for schedule(static) if (parallel_loop(std::size_t(ne)))
    for (long k = 0; k < long(ne); ++k) {
      if (p.elements[k].upper) {
        up_[k].s += alpha * up_[k].ds;
        up_[k].z += alpha * up_[k].dz;
      }
      if (p.elements[k].lower) {
        lo_[k].s += alpha * lo_[k].ds;
        lo_[k].z += alpha * lo_[k].dz;
      }
    }
    for (auto& sd : sides_) {
      sd.s += alpha * sd.ds;
      sd.z += alpha * sd.dz;
    }
    last_alpha = alpha;
    stalls = alpha < kVanishedStep ? stalls + 1 : 0;
    if (stalls >= kVanishedSteps)
      return finish(SolveStatus::NumericalFailure,
                    "step length vanished at iteration " + std::to_string(it) +
                        (best_pcert < kLooksInfeasible ? " (the problem looks infeasible)" : ""));
  }
}

}  // namespace

std::unique_ptr<ProjectionSolver> make_ipm_solver(const SolverSettings& s) { return std::make_unique<IpmSolver>(s); }

}  // namespace taut
