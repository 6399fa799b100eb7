#include "engine/step/fabrics.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace taut {

const std::vector<MeasuredFabric>& measured_fabrics() {
  // Wang, Ramamoorthi and O'Brien 2011, as ARCSim's materials/*.json (density, stretching, bending).
  static const std::vector<MeasuredFabric> fabrics = {
      {"ivory-rib-knit",
       "underwear",
       "95% cotton, 5% spandex",
       0.276,
       {{{42.871021, -0.234556, 65.166023, 83.175644},
         {52.422512, 7.219094, 245.337158, -31.129513},
         {29.482058, -5.146112, 127.130753, 13.068157},
         {91.209549, 4.940307, 109.746452, 27.609430},
         {48.973385, -0.967226, 147.696823, -49.282963},
         {105.649139, 0.416488, 254.593491, 3.472504}}},
       {{{46.237591e-6, 63.086697e-6, 83.192772e-6, 97.574425e-6, 80.726685e-6},
         {30.015930e-6, 30.097424e-6, 30.172081e-6, 30.648300e-6, 24.726685e-6},
         {32.243889e-6, 37.341282e-6, 38.817448e-6, 39.812527e-6, 30.437820e-6}}}},
      {"pink-ribbon-brown",
       "blanket",
       "100% polyester",
       0.228,
       {{{151.503906, 106.028160, 244.830673, 30.250183},
         {164.124344, 33.689709, 268.195221, 30.074625},
         {152.584641, 107.251373, 210.614838, -62.760571},
         {209.604172, 175.223465, 220.198120, 129.643188},
         {98.879021, 107.085518, 326.209442, 44.475986},
         {96.805817, 54.626881, 359.792633, 30.340616}}},
       {{{117.070122e-6, 202.682922e-6, 298.615936e-6, 244.588867e-6, 238.437820e-6},
         {87.509773e-6, 36.396919e-6, 103.628098e-6, 91.630119e-6, 97.175949e-6},
         {59.774277e-6, 59.260632e-6, 64.199661e-6, 55.017326e-6, 59.221714e-6}}}},
      {"white-dots-on-blk",
       "tablecloth",
       "100% polyester",
       0.128,
       {{{2002.08618, 0.345588, 2027.48559, 19.189022},
         {2107.22753, 36.371597, 2171.73339, 16.904713},
         {2107.29882, 57.936157, 2153.30712, 24.392872},
         {2107.73291, 28.389059, 2132.72607, 101.462021},
         {2106.93750, 70.149529, 2121.87353, 38.054455},
         {2107.30786, 61.216290, 2150.47680, 37.668823}}},
       {{{51.713814e-6, 36.506981e-6, 66.360748e-6, 52.729267e-6, 15.221714e-6},
         {40.659470e-6, 10.401686e-6, 20.847820e-6, 30.993469e-6, 12.726685e-6},
         {31.282822e-6, 22.910311e-6, 26.350384e-6, 30.637762e-6, 16.726685e-6}}}},
      {"navy-sparkle-sweat",
       "sweater",
       "96% polyester, 4% spandex",
       0.224,
       {{{12.486332, -19.875324, 3.272434, 17.616289},
         {32.172089, 56.012760, 283.466370, -2.438436},
         {48.565407, 94.126335, 180.101227, 4.439080},
         {77.093796, 2.958664, 91.251160, 6.107700},
         {126.205986, 84.471718, 305.131531, 38.495132},
         {92.343170, 117.527084, 243.264908, 47.338436}}},
       {{{59.469658e-6, 37.500004e-6, 35.787308e-6, 35.737106e-6, 21.033506e-6},
         {40.072277e-6, 37.446949e-6, 35.206612e-6, 24.871773e-6, 9.033506e-6},
         {45.625023e-6, 39.520981e-6, 30.734119e-6, 23.301662e-6, 13.033506e-6}}}},
      {"camel-ponte-roma",
       "jacket",
       "60% polyester, 40% rayon",
       0.284,
       {{{31.146198, -12.802702, 44.028667, 31.896357},
         {78.707756, 26.754574, 268.680725, 27.743423},
         {67.368431, 77.767944, 182.273407, -14.661531},
         {113.367035, 54.802021, 175.126572, 44.657330},
         {144.294830, 111.404854, 138.422150, -29.861851},
         {143.933365, 49.654823, 191.777588, 39.491055}}},
       {{{36.348366e-6, 49.585537e-6, 45.744080e-6, 47.413387e-6, 20.726685e-6},
         {33.013252e-6, 29.744385e-6, 35.103642e-6, 34.041019e-6, 14.439938e-6},
         {37.157593e-6, 34.107452e-6, 33.229435e-6, 34.685535e-6, 10.439938e-6}}}},
      {"gray-interlock",
       "t-shirt",
       "60% cotton, 40% polyester",
       0.187,
       {{{16.593832, -14.695990, 34.477123, 36.860302},
         {46.364765, 53.694656, 261.013855, -29.691301},
         {49.285110, 87.596100, 206.373993, 22.768457},
         {123.989220, 105.181770, 365.966217, 44.217571},
         {139.686325, 73.592560, 413.553162, -174.43853},
         {127.443810, 85.848587, 405.872833, 32.238411}}},
       {{{23.191698e-6, 32.932217e-6, 34.406498e-6, 39.014420e-6, 23.382786e-6},
         {24.749964e-6, 18.651314e-6, 16.370552e-6, 25.095791e-6, 8.860165e-6},
         {14.267624e-6, 7.052906e-6, 14.515154e-6, 24.665127e-6, 19.383726e-6}}}},
      {"11oz-black-denim",
       "jeans",
       "99% cotton, 1% spandex",
       0.324,
       {{{205.352005, 10.234077, 1013.88629, 53.387184},
         {232.027634, 40.646339, 1052.84289, 64.980499},
         {224.592209, 40.384563, 1054.43444, 67.184807},
         {225.951050, 62.095657, 1059.59741, 83.992020},
         {226.039566, 40.502792, 1058.27771, 75.118423},
         {225.767487, 40.917892, 1051.55712, 71.810631}}},
       {{{64.196457e-6, 60.286175e-6, 60.943428e-6, 62.433697e-6, 19.824701e-6},
         {73.384567e-6, 59.671982e-6, 61.080757e-6, 68.242569e-6, 36.033474e-6},
         {96.951576e-6, 107.848228e-6, 113.060738e-6, 120.569740e-6, 79.781021e-6}}}},
      {"white-swim-solid",
       "swimsuit",
       "87% nylon, 13% spandex",
       0.204,
       {{{47.971176, 6.834521, 104.615456, 60.773663},
         {40.369045, 23.092957, 169.666290, -24.681890},
         {40.291599, 48.142597, 138.261612, 9.002558},
         {51.393467, -32.966949, 79.881721, 35.973194},
         {51.500938, 1.868910, 63.693932, -37.540417},
         {68.621185, 40.131950, 124.468513, 36.199604}}},
       {{{60.237942e-6, 56.357208e-6, 69.698593e-6, 55.305969e-6, 34.705532e-6},
         {58.803211e-6, 63.121964e-6, 61.379181e-6, 47.971302e-6, 19.383726e-6},
         {51.018833e-6, 50.741455e-6, 50.570576e-6, 50.006001e-6, 24.556618e-6}}}},
      {"tango-red-jet-set",
       "jacket",
       "100% polyester",
       0.113,
       {{{43.067627, 54.373299, 171.424835, 14.314700},
         {75.151695, 82.195221, 236.163773, -7.230383},
         {57.548206, 89.637825, 224.553848, 3.932043},
         {107.244377, 124.801788, 364.583557, 41.386868},
         {178.734039, 178.488907, 371.764618, -30.898058},
         {227.028687, -21.865427, 404.867188, 62.636021}}},
       {{{14.293814e-6, 8.949391e-6, 30.011126e-6, 36.081490e-6, 18.363136e-6},
         {21.951700e-6, 22.446325e-6, 18.408735e-6, 19.598495e-6, 12.071854e-6},
         {20.345654e-6, 22.696880e-6, 15.698071e-6, 13.466827e-6, 7.556618e-6}}}},
      {"royal-target",
       "pants",
       "65% cotton, 35% polyester",
       0.220,
       {{{2016.55456, 9.170511, 2034.97644, 104.759674},
         {2109.51684, 38.604588, 2173.93969, 19.129177},
         {2109.78002, 60.165310, 2155.51367, 27.817890},
         {2110.33349, 30.987429, 2135.07910, 121.482445},
         {2109.16015, 72.393326, 2124.13525, 40.810982},
         {2109.52612, 63.424015, 2152.73852, 39.885654}}},
       {{{125.409805e-6, 167.284561e-6, 215.412750e-6, 215.090790e-6, 223.861038e-6},
         {107.997696e-6, 120.583267e-6, 144.141678e-6, 140.606689e-6, 153.048309e-6},
         {125.409805e-6, 167.284561e-6, 215.412750e-6, 215.090790e-6, 227.861038e-6}}}},
  };
  return fabrics;
}

const MeasuredFabric* find_fabric(std::string_view name) {
  for (const MeasuredFabric& f : measured_fabrics())
    if (f.name == name) return &f;
  return nullptr;
}

std::string fabric_names() {
  std::string s;
  for (const MeasuredFabric& f : measured_fabrics()) s += (s.empty() ? "" : ", ") + f.name;
  return s;
}

double measured_membrane_energy(const MeasuredFabric& f, const Eigen::Matrix2d& G) {
  // principal axes of the right Cauchy-Green tensor C = 2 G + I (ascending eigenvalues)
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(2.0 * G + Eigen::Matrix2d::Identity());
  const double stretch = std::sqrt(std::max(es.eigenvalues()[1], 0.0));
  const Eigen::Vector2d axis = es.eigenvectors().col(1);
  const double angle = std::atan2(std::abs(axis.y()), std::abs(axis.x()));  // in [0, pi/2]
  const double a = std::clamp(angle / (std::numbers::pi / 8), 0.0, 4.0);
  const int i = std::min(int(a), 3);
  const double fa = a - i, s = std::clamp((stretch - 1.0) * 6.0, 0.0, 1.0);
  std::array<double, 4> k;
  for (int c = 0; c < 4; ++c) {
    const double along = (1 - fa) * f.stretching[1 + i][c] + fa * f.stretching[2 + i][c];
    k[c] = 2.0 * std::max((1 - s) * f.stretching[0][c] + s * along, 0.0);
  }
  return 0.5 * k[0] * G(0, 0) * G(0, 0) + k[1] * G(0, 0) * G(1, 1) + 0.5 * k[2] * G(1, 1) * G(1, 1) +
         k[3] * G(0, 1) * G(0, 1);
}

FabricFit fit_fabric(const MeasuredFabric& f) {
  // normal equations of min sum (stretch a_i + shear b_i - W_i)^2
  Eigen::Matrix2d N = Eigen::Matrix2d::Zero();
  Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
  double ww = 0;
  std::vector<std::pair<Eigen::Vector2d, double>> samples;
  auto add = [&](const Eigen::Matrix2d& F) {
    const Eigen::Matrix2d G = 0.5 * (F.transpose() * F - Eigen::Matrix2d::Identity());
    const Eigen::Vector2d row(0.5 * (G(0, 0) * G(0, 0) + G(1, 1) * G(1, 1)), G(0, 1) * G(0, 1));
    const double w = measured_membrane_energy(f, G);
    N += row * row.transpose();
    rhs += w * row;
    ww += w * w;
    samples.emplace_back(row, w);
  };
  for (int m = 1; m <= 8; ++m) {
    const double lambda = 1.0 + m / 48.0, gamma = m / 48.0;
    for (int t = 0; t <= 8; ++t) {
      const double th = t * std::numbers::pi / 16;
      const Eigen::Vector2d n(std::cos(th), std::sin(th));
      add(Eigen::Matrix2d::Identity() + (lambda - 1.0) * n * n.transpose());
    }
    Eigen::Matrix2d S = Eigen::Matrix2d::Identity();
    S(0, 1) = gamma;
    add(S);
    add(S.transpose().eval());
  }
  const Eigen::Vector2d x = N.ldlt().solve(rhs);
  double rr = 0;
  for (const auto& [row, w] : samples) rr += std::pow(row.dot(x) - w, 2);

  FabricFit fit;
  fit.cloth.density = f.density;
  fit.cloth.stretch = x[0];
  fit.cloth.shear = x[1];
  fit.membrane_residual = ww > 0 ? std::sqrt(rr / ww) : 0.0;
  double sum = 0, lo = f.bending[0][0], hi = lo;
  for (const auto& row : f.bending)
    for (double ke : row) {
      sum += ke;
      lo = std::min(lo, ke);
      hi = std::max(hi, ke);
    }
  const double mean = sum / 15.0;
  fit.cloth.bend = mean / 4.0;
  fit.bending_spread = mean > 0 ? (hi - lo) / mean : 0.0;
  return fit;
}

double bending_length(const ClothParams& c, double g) { return std::cbrt(c.bend / (c.density * g)); }

}  // namespace taut
