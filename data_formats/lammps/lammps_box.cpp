#include "data_formats/lammps/lammps_box.hpp"

#include <cmath>
#include <stdexcept>

namespace graincal::formats {
namespace {
using V = std::array<double, 3>;
double dot(const V& a, const V& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V cross(const V& a, const V& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const V& a) { return std::sqrt(dot(a, a)); }
V scale(const V& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
}  // namespace

LammpsBox lammps_box_from_cell(const std::array<double, 9>& h) {
  const V a{h[0], h[3], h[6]}, b{h[1], h[4], h[7]}, c{h[2], h[5], h[8]};
  const double det = dot(a, cross(b, c));
  if (!(det > 0)) throw std::invalid_argument("LAMMPS box: the cell must have det h > 0");
  LammpsBox box;
  const V ahat = scale(a, 1.0 / norm(a));
  const V n = cross(a, b);
  const V nhat = scale(n, 1.0 / norm(n));
  const V yhat = cross(nhat, ahat);
  box.lx = norm(a);
  box.xy = dot(b, ahat);
  box.ly = dot(b, yhat);
  box.xz = dot(c, ahat);
  box.yz = dot(c, yhat);
  box.lz = dot(c, nhat);
  // Tilts that are zero to round-off are set to zero so an orthogonal cell stays orthogonal.
  for (double* t : {&box.xy, &box.xz, &box.yz})
    if (std::abs(*t) < 1e-14 * box.lx) *t = 0.0;
  box.rotation = {ahat[0], ahat[1], ahat[2], yhat[0], yhat[1], yhat[2], nhat[0], nhat[1], nhat[2]};
  return box;
}

std::array<double, 3> LammpsBox::rotate(const double* x) const {
  const auto& q = rotation;
  return {q[0] * x[0] + q[1] * x[1] + q[2] * x[2], q[3] * x[0] + q[4] * x[1] + q[5] * x[2],
          q[6] * x[0] + q[7] * x[1] + q[8] * x[2]};
}

std::array<double, 3> LammpsBox::wrap(std::array<double, 3> x) const {
  // Fractional coordinates of the upper-triangular h, wrapped, back to Cartesian.
  double sz = x[2] / lz;
  double sy = (x[1] - yz * sz) / ly;
  double sx = (x[0] - xy * sy - xz * sz) / lx;
  for (double* s : {&sx, &sy, &sz}) {
    *s -= std::floor(*s);
    if (*s >= 1.0) *s = 0.0;
  }
  return {lx * sx + xy * sy + xz * sz, ly * sy + yz * sz, lz * sz};
}

}  // namespace graincal::formats
