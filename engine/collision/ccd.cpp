#include "engine/collision/ccd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace taut {

// Method (docs/collisions.md): both pair kinds are F(t,u,v) = G0(t) + u G1(t) + v G2(t) = 0 with each G a
// difference of two linearly moving vertices, so F is multilinear in (t,u,v). Over a box of (t,u,v), every
// component of F, and its projection on any fixed direction, takes its extremes at the 8 corners: if the
// corner values (widened by a bound on their rounding error, and by the thickness) are all on one side of
// zero, the box holds no contact. Boxes are examined earliest time first and split until excluded or tiny.

namespace {

constexpr double kEps = 0x1p-53;  // unit roundoff
// u and v are split no finer than this, so box bounds are multiples of 2^-52 and 1 - u, 1 - u - v are exact
constexpr double kMinUv = 0x1p-51;
constexpr double kMinT = 0x1p-60;

struct Pairs {  // G_m = x[a[m]] - x[b[m]]
  int a[3], b[3];
};
// F is written from the corner ("anchor") of the (u,v) domain nearest the box, F = G0 + al G1 + be G2, so that
// near a corner the large terms are multiplied by small weights and the rounding bound stays small.
// VF, F = P - ((1-u-v) A + u B + v C): anchor A (al, be) = (u, v); B: (1-u-v, v); C: (u, 1-u-v).
constexpr Pairs kVf[3] = {{{0, 1, 1}, {1, 2, 3}}, {{0, 2, 2}, {2, 1, 3}}, {{0, 3, 3}, {3, 2, 1}}};
// EE, F = A(u) - B(v), anchor (ua, vb): G0 = A_ua - B_vb, G1 = A_(1-ua) - A_ua, G2 = B_vb - B_(1-vb),
// (al, be) = (ua ? 1-u : u, vb ? 1-v : v); index ua + 2 vb.
constexpr Pairs kEe[4] = {
    {{0, 1, 2}, {2, 0, 3}}, {{1, 0, 2}, {2, 1, 3}}, {{0, 1, 3}, {3, 0, 2}}, {{1, 0, 3}, {3, 1, 2}}};

struct Box {
  double t0, t1, u0, u1, v0, v1;
  int depth;
};
// earliest start first, then deepest first (so ties along a contact region go straight down, not wide)
bool later(const Box& a, const Box& b) { return a.t0 != b.t0 ? a.t0 > b.t0 : a.depth < b.depth; }

struct Anchor {
  // G_m(t) = g0[m] + t gd[m], g0 = x_a(0) - x_b(0), gd = (x_a(1) - x_a(0)) - (x_b(1) - x_b(0)); [m][axis]
  double g0[3][3], gd[3][3];
  // Rounding: G_m(t) as computed is off by at most eps (2|g0| + |dx_a| + |dx_b| + 3|gd|), and
  // F = G0 + al G1 + be G2 by sum_m w_m (that + 3 eps (|g0| + |gd|)) with w = (1, |al|, |be|) (first order).
  // W holds eps (5|g0| + |dx_a| + |dx_b| + 6|gd|); twice that covers the higher orders. Exact zeros (a
  // vertex that does not move along an axis, equal coordinates) contribute nothing, which keeps the bound
  // tight in the axis-aligned degenerate cases the benchmarks are full of.
  double W[3][3];

  void init(const Pairs& g, const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1) {
    for (int m = 0; m < 3; ++m)
      for (int k = 0; k < 3; ++k) {
        int ia = g.a[m], ib = g.b[m];
        double dxa = x1[ia][k] - x0[ia][k], dxb = x1[ib][k] - x0[ib][k];
        g0[m][k] = x0[ia][k] - x0[ib][k];
        gd[m][k] = dxa - dxb;
        W[m][k] = kEps * (5 * std::abs(g0[m][k]) + std::abs(dxa) + std::abs(dxb) + 6 * std::abs(gd[m][k]));
      }
  }
  void err(double al, double be, double out[3]) const {  // over a box with |al| <= al, |be| <= be
    for (int k = 0; k < 3; ++k) out[k] = 2 * (W[0][k] + al * W[1][k] + be * W[2][k]) + 1e-300;  // + underflow
  }
  void G(double t, double out[3][3]) const {  // out[m][k]
    for (int m = 0; m < 3; ++m)
      for (int k = 0; k < 3; ++k) out[m][k] = g0[m][k] + t * gd[m][k];
  }
};

struct Query {
  Anchor an[4];  // VF: A, B, C; EE: the four (ua, vb)
  double d;      // thickness
  bool vf;

  // the anchor for a box, and the weights (al, be) of its corner (u, v), exact
  int anchor(const double uc, const double vc) const {
    if (vf) {
      double w = 1 - uc - vc;
      return w >= uc && w >= vc ? 0 : uc >= vc ? 1 : 2;
    }
    return (uc > 0.5) + 2 * (vc > 0.5);
  }
  void weights(int a, double u, double v, double& al, double& be) const {
    if (vf) {
      al = a == 1 ? 1 - u - v : u;
      be = a == 2 ? 1 - u - v : v;
    } else {
      al = (a & 1) ? 1 - u : u;
      be = (a & 2) ? 1 - v : v;
    }
  }
  Vec3 F(double t, double u, double v) const {  // from anchor 0 (for the normal only)
    double gg[3][3];
    an[0].G(t, gg);
    return {gg[0][0] + u * gg[1][0] + v * gg[2][0], gg[0][1] + u * gg[1][1] + v * gg[2][1],
            gg[0][2] + u * gg[1][2] + v * gg[2][2]};
  }
};

// true when the projections w . F of the corners are certainly all beyond the thickness on one side
bool separates(const double w[3], const double F[8][3], const double fmax[3], const double err[3], const Query& q) {
  double lo = INFINITY, hi = -INFINITY;
  for (int c = 0; c < 8; ++c) {
    double g = w[0] * F[c][0] + w[1] * F[c][1] + w[2] * F[c][2];
    lo = std::min(lo, g);
    hi = std::max(hi, g);
  }
  double bound = 0, w1 = 0;
  for (int k = 0; k < 3; ++k) {
    bound += std::abs(w[k]) * (err[k] + 4 * kEps * fmax[k]);
    w1 += std::abs(w[k]);
  }
  double thr = (q.d * w1 + bound) * (1 + 8 * kEps);  // |w . F| <= |w|_2 |F| <= |w|_1 d
  return lo > thr || hi < -thr;
}

Vec3 contact_normal(const Query& q, double t, double u, double v, double scale) {
  double gg[3][3];
  q.an[0].G(t, gg);
  Vec3 g1(gg[1][0], gg[1][1], gg[1][2]), g2(gg[2][0], gg[2][1], gg[2][2]);
  Vec3 n = g1.cross(g2);  // the triangle's normal, or the edges' cross product
  Vec3 f0 = q.F(0, u, v), motion = q.F(1, u, v) - f0;
  double tiny = 1e-12 * scale;
  if (n.norm() <= tiny * scale) n = f0;  // degenerate triangle or parallel edges: the start offset
  if (n.norm() <= tiny) n = -motion;     // ... or against the relative motion
  if (n.norm() <= tiny && g1.norm() > tiny)
    n = g1.cross(Vec3::UnitX()).norm() > g1.cross(Vec3::UnitY()).norm() ? g1.cross(Vec3::UnitX())
                                                                        : g1.cross(Vec3::UnitY());
  if (n.norm() <= tiny * tiny) n = Vec3::UnitZ();
  n.normalize();
  double s = n.dot(f0);
  if (s < 0 || (std::abs(s) <= tiny && n.dot(motion) > 0)) n = -n;  // separated at the start
  return n;
}

// One function: the interval subdivision keeps its queue of boxes, the earliest-time bound and the
// conservative rounding in one loop; splitting them would pass all of it between pieces.
CcdResult ccd(const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1, const CcdOptions& opt, bool vf) {
  CcdResult r;
  Query q;
  q.vf = vf;
  q.d = std::max(opt.thickness, 0.0);
  // swept bounding boxes of the two sides: exact comparisons, so this never drops a contact
  int n1 = vf ? 1 : 2;
  double scale = 0;
  for (int k = 0; k < 3; ++k) {
    double lo1 = INFINITY, hi1 = -INFINITY, lo2 = INFINITY, hi2 = -INFINITY;
    for (int j = 0; j < 4; ++j) {
      double a = x0[j][k], b = x1[j][k];
      double& lo = j < n1 ? lo1 : lo2;
      double& hi = j < n1 ? hi1 : hi2;
      lo = std::min({lo, a, b});
      hi = std::max({hi, a, b});
    }
    double thr = q.d * (1 + 4 * kEps);
    if (lo1 - hi2 > thr || lo2 - hi1 > thr) return r;
    scale = std::max(scale, std::max(hi1, hi2) - std::min(lo1, lo2));
  }
  for (int a = 0; a < (vf ? 3 : 4); ++a) q.an[a].init(vf ? kVf[a] : kEe[a], x0, x1);
  double tol = opt.tolerance * scale;

  // Phase 1 looks for a contact depth first (a stack, the earlier half on top). Once one is found, phase 2
  // (a heap, earliest start first) raises the lower bound on the contact time: it ends when every box still
  // open starts within time_tolerance of the earliest contact box.
  thread_local std::vector<Box> boxes;
  boxes.clear();
  boxes.push_back({0, 1, 0, 1, 0, 1, 0});
  bool found = false;
  Box best{};        // the earliest small box (the contact's weights come from it)
  double lower = 1;  // phase 2: starts of boxes left open within the time tolerance
  while (!boxes.empty()) {
    if (found) {
      if (boxes.front().t0 >= std::min(best.t0, lower) - opt.time_tolerance) break;
      std::pop_heap(boxes.begin(), boxes.end(), later);
    }
    Box b = boxes.back();
    boxes.pop_back();
    ++r.boxes;
    if (vf && b.u0 + b.v0 > 1) continue;  // outside the triangle (rounding only keeps more)
    double F[8][3], fmax[3] = {0, 0, 0}, flo[3], fhi[3];
    double n[3], al[4], be[4], almax = 0, bemax = 0;
    int ai = q.anchor(0.5 * (b.u0 + b.u1), 0.5 * (b.v0 + b.v1));
    const Anchor& an = q.an[ai];
    for (int c = 0; c < 4; ++c) {
      q.weights(ai, (c & 1) ? b.u1 : b.u0, (c & 2) ? b.v1 : b.v0, al[c], be[c]);
      almax = std::max(almax, std::abs(al[c]));
      bemax = std::max(bemax, std::abs(be[c]));
    }
    for (int ti = 0; ti < 2; ++ti) {
      double gg[3][3];
      an.G(ti ? b.t1 : b.t0, gg);
      if (ti == 0) {  // the triangle's normal or the edges' cross product (any anchor: up to sign)
        n[0] = gg[1][1] * gg[2][2] - gg[1][2] * gg[2][1];
        n[1] = gg[1][2] * gg[2][0] - gg[1][0] * gg[2][2];
        n[2] = gg[1][0] * gg[2][1] - gg[1][1] * gg[2][0];
      }
      for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 3; ++k) F[ti | (c << 1)][k] = gg[0][k] + al[c] * gg[1][k] + be[c] * gg[2][k];
    }
    double err[3];
    an.err(almax, bemax, err);
    bool excluded = false;
    bool small = true;  // the image is within the tolerance, or within the rounding floor, on every axis
    for (int k = 0; k < 3; ++k) {
      flo[k] = INFINITY;
      fhi[k] = -INFINITY;
      for (int c = 0; c < 8; ++c) {
        flo[k] = std::min(flo[k], F[c][k]);
        fhi[k] = std::max(fhi[k], F[c][k]);
      }
      fmax[k] = std::max(std::abs(flo[k]), std::abs(fhi[k]));
      double thr = (q.d + err[k]) * (1 + 8 * kEps);
      if (flo[k] > thr || fhi[k] < -thr) excluded = true;
      small = small && fhi[k] - flo[k] <= std::max(tol, 16 * err[k]);
    }
    if (excluded) continue;
    if (separates(n, F, fmax, err, q)) continue;
    double mid[3] = {0, 0, 0};
    for (int c = 0; c < 8; ++c)
      for (int k = 0; k < 3; ++k) mid[k] += F[c][k];
    if (separates(mid, F, fmax, err, q)) continue;

    // split the dimension along which F changes most
    double sens[3] = {0, 0, 0};
    for (int c = 0; c < 8; ++c)
      for (int dim = 0; dim < 3; ++dim) {
        if (c & (1 << dim)) continue;
        for (int k = 0; k < 3; ++k) sens[dim] = std::max(sens[dim], std::abs(F[c | (1 << dim)][k] - F[c][k]));
      }
    double width[3] = {b.t1 - b.t0, b.u1 - b.u0, b.v1 - b.v0};
    int dim = -1;
    for (int i = 0; i < 3; ++i)
      if (width[i] >= (i ? kMinUv : kMinT) && (dim < 0 || sens[i] > sens[dim])) dim = i;
    bool tiny = small || dim < 0;
    // phase 2 only needs to raise the box's start: split the time (its lower half is often excluded at once)
    // down to the time tolerance; then the box's start just joins the lower bound
    if (found && !tiny) {
      if (width[0] > opt.time_tolerance) {
        dim = 0;
      } else {
        lower = std::min(lower, b.t0);
        continue;
      }
    }
    if (tiny || r.boxes >= opt.max_boxes) {  // a contact within the tolerance, or too much work
      if (!found || b.t0 < best.t0) best = b;
      if (!found) std::make_heap(boxes.begin(), boxes.end(), later);
      found = true;
      if (tiny) continue;
      boxes.push_back(b);  // still open
      break;
    }
    Box lo = b, hi = b;
    lo.depth = hi.depth = b.depth + 1;
    double* l = dim == 0 ? &lo.t1 : dim == 1 ? &lo.u1 : &lo.v1;
    double* h = dim == 0 ? &hi.t0 : dim == 1 ? &hi.u0 : &hi.v0;
    double m = dim == 0 ? 0.5 * (b.t0 + b.t1) : dim == 1 ? 0.5 * (b.u0 + b.u1) : 0.5 * (b.v0 + b.v1);
    *l = m;
    *h = m;
    boxes.push_back(hi);
    if (found) std::push_heap(boxes.begin(), boxes.end(), later);
    boxes.push_back(lo);
    if (found) std::push_heap(boxes.begin(), boxes.end(), later);
  }
  if (!found) return r;
  // the earliest time any open box or the contact box starts: a lower bound on the contact time
  r.hit = true;
  r.t = std::min(best.t0, lower);
  for (const Box& b : boxes) r.t = std::min(r.t, b.t0);
  double u = 0.5 * (best.u0 + best.u1), v = 0.5 * (best.v0 + best.v1);
  if (vf && u + v > 1) {
    double s = u + v;
    u /= s;
    v /= s;
  }
  r.alpha = vf ? std::array<double, 4>{1, 1 - u - v, u, v} : std::array<double, 4>{1 - u, u, 1 - v, v};
  r.normal = contact_normal(q, r.t, u, v, scale);
  if (q.d > 0) {
    // A pair found within the thickness, still apart: the direction between its nearest points
    // at the contact time is the one that separates it. The cross product of two nearly parallel
    // edges (stacked layers) may lie almost in the cloth's plane, and a row along it would push
    // the layers sideways, stretching them, instead of apart.
    std::array<Vec3, 4> at;
    for (int k = 0; k < 4; ++k) at[k] = (1 - r.t) * x0[k] + r.t * x1[k];
    const Closest c =
        vf ? point_triangle_closest(at[0], at[1], at[2], at[3]) : segment_segment_closest(at[0], at[1], at[2], at[3]);
    if (c.distance > 0.1 * q.d) {
      const Vec3 side1 = vf ? at[0] : Vec3(c.w[0] * at[0] + c.w[1] * at[1]);
      const Vec3 side2 =
          vf ? Vec3(c.w[0] * at[1] + c.w[1] * at[2] + c.w[2] * at[3]) : Vec3(c.w[2] * at[2] + c.w[3] * at[3]);
      r.normal = (side1 - side2) / c.distance;
      r.alpha = vf ? std::array<double, 4>{1, c.w[0], c.w[1], c.w[2]} : c.w;
    }
  }
  return r;
}

}  // namespace

CcdResult vertex_face_ccd(const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1, const CcdOptions& opt) {
  return ccd(x0, x1, opt, true);
}
CcdResult edge_edge_ccd(const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1, const CcdOptions& opt) {
  return ccd(x0, x1, opt, false);
}

namespace {

// parameter s in [0, 1] of the point of segment ab closest to p
double segment_param(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double dd = d.squaredNorm();
  return dd > 0 ? std::clamp((p - a).dot(d) / dd, 0.0, 1.0) : 0.0;
}

}  // namespace

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const double s = segment_param(p, a, b);
  return (p - (a + s * (b - a))).norm();
}

Closest point_triangle_closest(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  // Inside the face's prism the nearest point is the projection on its plane; anywhere else it
  // lies on the boundary. A (nearly) flat triangle has only its boundary.
  Closest best;
  best.distance = std::numeric_limits<double>::infinity();
  const std::array<Vec3, 3> corner{a, b, c};
  for (int k = 0; k < 3; ++k) {
    const Vec3& e0 = corner[k];
    const Vec3& e1 = corner[(k + 1) % 3];
    const double s = segment_param(p, e0, e1);
    const double d = (p - (e0 + s * (e1 - e0))).norm();
    if (d < best.distance) {
      best.distance = d;
      best.w = {0, 0, 0, 0};
      best.w[k] = 1 - s;
      best.w[(k + 1) % 3] = s;
    }
  }
  const Vec3 n = (b - a).cross(c - a);
  const double nn = n.squaredNorm();
  if (!(nn > 1e-24 * std::pow((b - a).squaredNorm() + (c - a).squaredNorm(), 2))) return best;
  const Vec3 q = p - a;
  const double u = (b - a).cross(q).dot(n) / nn;  // weight of c
  const double v = q.cross(c - a).dot(n) / nn;    // weight of b
  const double d = std::abs(q.dot(n)) / std::sqrt(nn);
  if (u >= 0 && v >= 0 && u + v <= 1 && d < best.distance) {
    best.distance = d;
    best.w = {1 - u - v, v, u, 0};
  }
  return best;
}

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  return point_triangle_closest(p, a, b, c).distance;
}

Closest segment_segment_closest(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  // the lines' closest points when both fall within the segments; otherwise the minimum is on
  // the boundary of the parameter square, a point against a segment
  Closest best;
  best.distance = std::numeric_limits<double>::infinity();
  auto consider = [&](double s, double t) {
    const double d = (a0 + s * (a1 - a0) - (b0 + t * (b1 - b0))).norm();
    if (d < best.distance) {
      best.distance = d;
      best.w = {1 - s, s, 1 - t, t};
    }
  };
  consider(0, segment_param(a0, b0, b1));
  consider(1, segment_param(a1, b0, b1));
  consider(segment_param(b0, a0, a1), 0);
  consider(segment_param(b1, a0, a1), 1);
  const Vec3 da = a1 - a0, db = b1 - b0, r = a0 - b0;
  const double A = da.squaredNorm(), B = da.dot(db), C = db.squaredNorm(), D = da.dot(r), E = db.dot(r);
  const double det = A * C - B * B;
  if (!(det > 1e-12 * A * C)) return best;  // parallel or degenerate
  const double s = (B * E - C * D) / det, t = (A * E - B * D) / det;
  if (s >= 0 && s <= 1 && t >= 0 && t <= 1) consider(s, t);
  return best;
}

double segment_segment_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  return segment_segment_closest(a0, a1, b0, b1).distance;
}

}  // namespace taut
