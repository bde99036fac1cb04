// preview.png: a shaded picture of a mesh from outside, by a small software rasteriser
// (orthographic projection, z-buffer, two-sided Lambert shading from a head light, Gouraud
// interpolation of the per-vertex shade and colour).
#pragma once

#include <opencv2/core.hpp>

#include "bodyslam/io/ply.h"

namespace bodyslam::slam {

struct PreviewOptions {
  int width = 800;  // image width in pixels
  int height = 0;   // image height; 0 = from the mesh's projected aspect (width/4 .. width)
  // View: the camera looks at the mesh's centre along its axis of least extent (PCA of the
  // vertices), tilted by `elevation_deg` towards the middle axis so that depth is visible; the
  // longest axis runs left to right. The whole mesh fits with `margin` (fraction) to spare.
  double elevation_deg = 30;
  double margin = 0.05;
  double ambient = 0.25;   // shade of surfaces seen edge-on (0..1)
  bool use_colors = true;  // vertex colours when the mesh has them, else light grey
  // Scale vertex colours so that their median brightness becomes this (endoscope images are dark
  // away from the light; gain limited to 1..8); 0 = colours as they are.
  double auto_exposure = 170;
  cv::Scalar background = cv::Scalar(40, 40, 40);  // BGR
};

// Renders the triangles of `mesh` (BGR CV_8UC3 of the options' size). Normals: the mesh's own
// when present, else face normals. A mesh without triangles gives the background only.
cv::Mat RenderPreview(const io::Mesh& mesh, const PreviewOptions& options = {});

}  // namespace bodyslam::slam
