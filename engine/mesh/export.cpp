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

}  // namespace

void write_meshes(const std::string& path, const std::vector<ExportMesh>& meshes, MeshFormat format) {
  const std::string part = path + ".part";
  File out{std::fopen(part.c_str(), "w")};
  if (!out.f) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  long nv = 0, nf = 0;
  for (const auto& m : meshes) nv += long(m.x.rows()), nf += long(m.f.rows());
  // %.9g: positions round-trip through float (assimp) and stay short
  if (format == MeshFormat::Obj) {
    std::fprintf(out.f, "# taut: %zu meshes, %ld vertices, %ld triangles\n", meshes.size(), nv, nf);
    long base = 1;  // OBJ counts vertices from 1, across objects
    for (const auto& m : meshes) {
      std::fprintf(out.f, "o %s\n", m.name.c_str());
      for (Eigen::Index i = 0; i < m.x.rows(); ++i)
        std::fprintf(out.f, "v %.9g %.9g %.9g\n", m.x(i, 0), m.x(i, 1), m.x(i, 2));
      for (Eigen::Index t = 0; t < m.f.rows(); ++t)
        std::fprintf(out.f, "f %ld %ld %ld\n", base + m.f(t, 0), base + m.f(t, 1), base + m.f(t, 2));
      base += long(m.x.rows());
    }
  } else {
    std::fprintf(out.f, "ply\nformat ascii 1.0\ncomment taut\n");
    long v0 = 0, f0 = 0;
    for (const auto& m : meshes) {
      std::fprintf(out.f, "comment mesh %s vertices %ld %ld faces %ld %ld\n", m.name.c_str(), v0, long(m.x.rows()), f0,
                   long(m.f.rows()));
      v0 += long(m.x.rows()), f0 += long(m.f.rows());
    }
    std::fprintf(out.f, "element vertex %ld\nproperty float x\nproperty float y\nproperty float z\n", nv);
    std::fprintf(out.f, "element face %ld\nproperty list uchar int vertex_indices\nend_header\n", nf);
    for (const auto& m : meshes)
      for (Eigen::Index i = 0; i < m.x.rows(); ++i)
        std::fprintf(out.f, "%.9g %.9g %.9g\n", m.x(i, 0), m.x(i, 1), m.x(i, 2));
    long base = 0;
    for (const auto& m : meshes) {
      for (Eigen::Index t = 0; t < m.f.rows(); ++t)
        std::fprintf(out.f, "3 %ld %ld %ld\n", base + m.f(t, 0), base + m.f(t, 1), base + m.f(t, 2));
      base += long(m.x.rows());
    }
  }
  // PATH.part renamed into place: a mesh file is whole or absent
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

}  // namespace taut
