// CGAL polygon-soup readers for OFF / OBJ / PLY, kept out of every header (compile time).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/OBJ.h>
#include <CGAL/IO/OFF.h>
#include <CGAL/IO/PLY.h>

#include <sstream>

#include "sigparam/mesh/mesh_io.h"

namespace sigparam::detail {

Status readPolygonSoup(std::string_view bytes, std::string const& format, std::string_view name,
                       PolygonSoup& soup) {
  using Point = CGAL::Exact_predicates_inexact_constructions_kernel::Point_3;
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  // std::ios::binary so that binary PLY is read byte for byte.
  std::istringstream in(std::string(bytes), std::ios::in | std::ios::binary);
  bool ok = false;
  try {
    if (format == "off") ok = CGAL::IO::read_OFF(in, points, polygons);
    else if (format == "obj") ok = CGAL::IO::read_OBJ(in, points, polygons);
    else if (format == "ply") ok = CGAL::IO::read_PLY(in, points, polygons);
    else return invalidArgument(std::string(name) + ": unknown mesh format '" + format + "'");
  } catch (std::exception const& ex) {
    return invalidArgument(std::string(name) + ": " + format + " reader failed: " + ex.what());
  }
  if (!ok)
    return invalidArgument(std::string(name) + ": not a valid " + format + " file (CGAL reader failed)");
  soup.points.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    soup.points[i] = {CGAL::to_double(points[i].x()), CGAL::to_double(points[i].y()),
                      CGAL::to_double(points[i].z())};
  soup.polygons = std::move(polygons);
  return Status::ok();
}

}  // namespace sigparam::detail
