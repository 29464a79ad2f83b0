// Coloured PLY files through PCL, for looking at clouds, not for reading them back into
// adpro: binary little-endian, one `vertex` element with float x y z and uchar red green
// blue, which CloudCompare, Open3D and pcl_viewer all open. Several clouds go into one file,
// each in one colour, in the order given (a reader tells them apart by colour).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "adpro/cloud/point_cloud.h"
#include "adpro/status.h"

namespace adpro {

struct Rgb {
  std::uint8_t red = 0;
  std::uint8_t green = 0;
  std::uint8_t blue = 0;
};

// One part of a picture: its points (in the file's frame, meters) and their colour.
struct ColoredCloud {
  PointCloud cloud;
  Rgb color;
};

// Writes every part's points, part after part, as one dense cloud. A non-finite point is an
// InvalidArgument naming its part and index (a viewer would drop it silently); no points at
// all is an InvalidArgument too (PCL writes no binary PLY without points). A file that
// cannot be written is an Internal status naming the path.
Status WriteColoredPly(const std::string& path, const std::vector<ColoredCloud>& parts);

}  // namespace adpro
