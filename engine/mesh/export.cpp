#include "engine/mesh/export.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace taut {

namespace {

struct File {
  std::FILE* f;
  ~File() {
    if (f) std::fclose(f);
  }
};

// Writes PATH.part with `body` and renames it into place: a file is whole or absent.
template <class Body>
void write_atomically(const std::string& path, Body&& body) {
  const std::string part = path + ".part";
  File out{std::fopen(part.c_str(), "w")};
  if (!out.f) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  body(out.f);
  int err = 0;
  if (std::fflush(out.f) != 0 || std::ferror(out.f)) err = errno ? errno : EIO;
  if (std::fclose(out.f) != 0 && !err) err = errno;
  out.f = nullptr;
  if (!err && std::rename(part.c_str(), path.c_str()) != 0) err = errno;
  if (err) {
    std::remove(part.c_str());
    throw std::runtime_error(path + ": cannot write: " + std::strerror(err));
  }
}

// %.17g: every double reads back as itself
void write_number(std::FILE* f, double v) { std::fprintf(f, "%.17g", v); }

}  // namespace

void write_meshes(const std::string& path, const std::vector<ExportMesh>& meshes, MeshFormat format) {
  write_atomically(path, [&](std::FILE* f) {
    long nv = 0, nf = 0;
    for (const auto& m : meshes) nv += long(m.x.rows()), nf += long(m.f.rows());
    // %.17g: positions read back as the doubles they were
    if (format == MeshFormat::Obj) {
      std::fprintf(f, "# taut: %zu meshes, %ld vertices, %ld triangles\n", meshes.size(), nv, nf);
      long base = 1;  // OBJ counts vertices from 1, across objects
      for (const auto& m : meshes) {
        std::fprintf(f, "o %s\n", m.name.c_str());
        for (Eigen::Index i = 0; i < m.x.rows(); ++i)
          std::fprintf(f, "v %.17g %.17g %.17g\n", m.x(i, 0), m.x(i, 1), m.x(i, 2));
        for (Eigen::Index t = 0; t < m.f.rows(); ++t)
          std::fprintf(f, "f %ld %ld %ld\n", base + m.f(t, 0), base + m.f(t, 1), base + m.f(t, 2));
        base += long(m.x.rows());
      }
    } else {
      std::fprintf(f, "ply\nformat ascii 1.0\ncomment taut\n");
      long v0 = 0, f0 = 0;
      for (const auto& m : meshes) {
        std::fprintf(f, "comment mesh %s vertices %ld %ld faces %ld %ld\n", m.name.c_str(), v0, long(m.x.rows()), f0,
                     long(m.f.rows()));
        v0 += long(m.x.rows()), f0 += long(m.f.rows());
      }
      std::fprintf(f, "element vertex %ld\nproperty double x\nproperty double y\nproperty double z\n", nv);
      std::fprintf(f, "element face %ld\nproperty list uchar int vertex_indices\nend_header\n", nf);
      for (const auto& m : meshes)
        for (Eigen::Index i = 0; i < m.x.rows(); ++i)
          std::fprintf(f, "%.17g %.17g %.17g\n", m.x(i, 0), m.x(i, 1), m.x(i, 2));
      long base = 0;
      for (const auto& m : meshes) {
        for (Eigen::Index t = 0; t < m.f.rows(); ++t)
          std::fprintf(f, "3 %ld %ld %ld\n", base + m.f(t, 0), base + m.f(t, 1), base + m.f(t, 2));
        base += long(m.x.rows());
      }
    }
  });
}

void write_vtu(const std::string& path, const VtuGrid& g) {
  write_atomically(path, [&](std::FILE* f) {
    auto array = [&](const VtuGrid::Array& a) {
      std::fprintf(f, "<DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"ascii\">\n",
                   a.integer ? "Int32" : "Float64", a.name.c_str(), a.components);
      for (size_t i = 0; i < a.value.size(); ++i) {
        if (a.integer)
          std::fprintf(f, "%d", int(a.value[i]));
        else
          write_number(f, a.value[i]);
        std::fputc((i + 1) % size_t(a.components) == 0 ? '\n' : ' ', f);
      }
      std::fprintf(f, "</DataArray>\n");
    };
    std::fprintf(f,
                 "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
                 "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n"
                 "<Piece NumberOfPoints=\"%ld\" NumberOfCells=\"%zu\">\n",
                 long(g.points.rows()), g.cells.size());
    std::fprintf(f, "<PointData>\n");
    for (const auto& a : g.point_data) array(a);
    std::fprintf(f, "</PointData>\n<CellData>\n");
    for (const auto& a : g.cell_data) array(a);
    std::fprintf(f, "</CellData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for (Eigen::Index i = 0; i < g.points.rows(); ++i) {
      for (int c = 0; c < 3; ++c) {
        write_number(f, g.points(i, c));
        std::fputc(c < 2 ? ' ' : '\n', f);
      }
    }
    std::fprintf(
        f, "</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for (const auto& c : g.cells) {
      for (size_t k = 0; k < c.size(); ++k) std::fprintf(f, k + 1 < c.size() ? "%d " : "%d\n", c[k]);
    }
    std::fprintf(f, "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    long offset = 0;
    for (const auto& c : g.cells) std::fprintf(f, "%ld\n", offset += long(c.size()));
    std::fprintf(f, "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for (std::uint8_t t : g.types) std::fprintf(f, "%d\n", int(t));
    std::fprintf(f, "</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
  });
}

void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& steps) {
  write_atomically(path, [&](std::FILE* f) {
    std::fprintf(f,
                 "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
                 "byte_order=\"LittleEndian\">\n<Collection>\n");
    for (const auto& [t, file] : steps) {
      std::fprintf(f, "<DataSet timestep=\"%.15g\" group=\"\" part=\"0\" file=\"%s\"/>\n", t, file.c_str());
    }
    std::fprintf(f, "</Collection>\n</VTKFile>\n");
  });
}

namespace {

constexpr long kPc2Header = 32;

void put32(unsigned char* b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[i] = static_cast<unsigned char>(v >> (8 * i));
}
std::uint32_t get32(const unsigned char* b) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(b[i]) << (8 * i);
  return v;
}
std::uint32_t float_bits(float x) {
  std::uint32_t u;
  std::memcpy(&u, &x, 4);
  return u;
}

[[noreturn]] void pc2_fail(const std::string& path, const std::string& why) {
  throw std::runtime_error(path + ": " + why);
}

// the header's point and sample counts, checking its signature
std::pair<int, int> pc2_counts(std::FILE* f, const std::string& path) {
  unsigned char h[kPc2Header];
  if (std::fseek(f, 0, SEEK_SET) != 0 || std::fread(h, 1, sizeof h, f) != sizeof h)
    pc2_fail(path, "not a PC2 file (short header)");
  if (std::memcmp(h, "POINTCACHE2", 12) != 0 || get32(h + 12) != 1) pc2_fail(path, "not a PC2 file (signature)");
  return {int(get32(h + 16)), int(get32(h + 28))};
}

void pc2_set_samples(std::FILE* f, const std::string& path, int samples) {
  unsigned char b[4];
  put32(b, std::uint32_t(samples));
  if (std::fseek(f, 28, SEEK_SET) != 0 || std::fwrite(b, 1, 4, f) != 4 || std::fflush(f) != 0)
    pc2_fail(path, std::string("cannot write: ") + std::strerror(errno));
}

}  // namespace

void pc2_create(const std::string& path, int points, float start_frame, float sample_rate) {
  write_atomically(path, [&](std::FILE* f) {
    unsigned char h[kPc2Header] = {};
    std::memcpy(h, "POINTCACHE2", 12);  // with its terminating zero
    put32(h + 12, 1);
    put32(h + 16, std::uint32_t(points));
    put32(h + 20, float_bits(start_frame));
    put32(h + 24, float_bits(sample_rate));
    put32(h + 28, 0);
    std::fwrite(h, 1, sizeof h, f);
  });
}

void pc2_append(const std::string& path, const Points& x) {
  File io{std::fopen(path.c_str(), "r+b")};
  if (!io.f) pc2_fail(path, std::string("cannot write: ") + std::strerror(errno));
  const auto [points, samples] = pc2_counts(io.f, path);
  if (points != int(x.rows()))
    pc2_fail(path, "holds " + std::to_string(points) + " points, this sample has " + std::to_string(x.rows()));
  std::vector<unsigned char> b(size_t(points) * 12);
  for (int i = 0; i < points; ++i)
    for (int c = 0; c < 3; ++c) put32(b.data() + 12 * i + 4 * c, float_bits(float(x(i, c))));
  // the sample first, then the count that includes it: a reader never counts a sample not written
  const long at = kPc2Header + long(samples) * long(points) * 12;
  if (std::fseek(io.f, at, SEEK_SET) != 0 || std::fwrite(b.data(), 1, b.size(), io.f) != b.size() ||
      std::fflush(io.f) != 0)
    pc2_fail(path, std::string("cannot write: ") + std::strerror(errno));
  pc2_set_samples(io.f, path, samples + 1);
  if (std::fclose(io.f) != 0) {
    io.f = nullptr;
    pc2_fail(path, std::string("cannot write: ") + std::strerror(errno));
  }
  io.f = nullptr;
}

void pc2_truncate(const std::string& path, int samples) {
  File io{std::fopen(path.c_str(), "r+b")};
  if (!io.f) pc2_fail(path, std::string("cannot open: ") + std::strerror(errno));
  const auto [points, have] = pc2_counts(io.f, path);
  if (have < samples)
    pc2_fail(path, "holds " + std::to_string(have) + " samples, the run needs " + std::to_string(samples));
  pc2_set_samples(io.f, path, samples);
  std::fclose(io.f);
  io.f = nullptr;
  std::error_code ec;
  std::filesystem::resize_file(path, std::uintmax_t(kPc2Header + long(samples) * long(points) * 12), ec);
  if (ec) pc2_fail(path, "cannot truncate: " + ec.message());
}

}  // namespace taut
