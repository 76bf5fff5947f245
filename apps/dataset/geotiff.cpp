// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/geotiff.hpp"

#include <algorithm>
#include <cctype>
#include <cstdarg>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <geotiff.h>
#include <geovalues.h>
#include <tiffio.h>
#include <xtiffio.h>

#include "dataset/atomic_file.hpp"

namespace undergrowth::apps {
namespace {

constexpr ttag_t kGdalNoDataTag = 42113;  // GDAL's NoData value, ASCII

// libtiff learns GDAL's NoData tag once per process (the extender chain keeps the previous one).
TIFFExtendProc previous_extender = nullptr;
void add_gdal_tags(TIFF* tif) {
  static const TIFFFieldInfo info[] = {{kGdalNoDataTag, -1, -1, TIFF_ASCII, FIELD_CUSTOM, 1, 0,
                                        const_cast<char*>("GDALNoDataValue")}};
  TIFFMergeFieldInfo(tif, info, 1);
  if (previous_extender) previous_extender(tif);
}
void register_gdal_tags() {
  static const bool done = [] {
    previous_extender = TIFFSetTagExtender(add_gdal_tags);
    return true;
  }();
  (void)done;
}

// Silences libtiff's own stderr messages: failures are reported by our exceptions.
void quiet(const char*, const char*, va_list) {}

template <typename T>
void write(const std::filesystem::path& file,
           const Grid<T>& grid,
           const GeoReference& geo,
           bool is_float) {
  grid.geometry.validate();
  if (grid.rows() == 0 || grid.cols() == 0) {
    throw std::invalid_argument(file.string() + ": cannot write an empty raster (" +
                                std::to_string(grid.rows()) + " x " + std::to_string(grid.cols()) +
                                ")");
  }
  if (grid.data.size() != grid.geometry.size()) {
    throw std::invalid_argument(file.string() + ": grid data size does not match its geometry");
  }
  register_gdal_tags();
  TIFFSetErrorHandler(quiet);
  TIFFSetWarningHandler(quiet);
  write_file_atomically(file, [&](const std::filesystem::path& tmp) {
    TIFF* tif = XTIFFOpen(tmp.c_str(), "w");
    if (tif == nullptr) throw std::runtime_error(file.string() + ": cannot open for writing");
    bool ok = true;
    ok = ok && TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, static_cast<std::uint32_t>(grid.cols()));
    ok = ok && TIFFSetField(tif, TIFFTAG_IMAGELENGTH, static_cast<std::uint32_t>(grid.rows()));
    ok = ok && TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    ok = ok && TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, static_cast<int>(8 * sizeof(T)));
    ok = ok && TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT,
                            is_float ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT);
    ok = ok && TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    ok = ok && TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    ok = ok && TIFFSetField(tif, TIFFTAG_COMPRESSION, COMPRESSION_LZW);
    ok = ok && TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tif, 0));
    const double res = grid.geometry.resolution;
    const double x0 = geo.frame_origin.x() + grid.geometry.origin.x();
    const double y0 = geo.frame_origin.y() + grid.geometry.origin.y();
    double transform[16] = {res, 0.0, 0.0, x0,  0.0, res, 0.0, y0,
                            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0};
    ok = ok && TIFFSetField(tif, TIFFTAG_GEOTRANSMATRIX, 16, transform);
    if (is_float) ok = ok && TIFFSetField(tif, kGdalNoDataTag, "nan");
    GTIF* gtif = ok ? GTIFNew(tif) : nullptr;
    if (gtif != nullptr) {
      GTIFKeySet(gtif, GTRasterTypeGeoKey, TYPE_SHORT, 1, RasterPixelIsArea);
      if (geo.epsg) {
        GTIFKeySet(gtif, GTModelTypeGeoKey, TYPE_SHORT, 1, ModelTypeProjected);
        GTIFKeySet(gtif, ProjectedCSTypeGeoKey, TYPE_SHORT, 1, *geo.epsg);
      }
      ok = GTIFWriteKeys(gtif) != 0;
      GTIFFree(gtif);
    } else {
      ok = false;
    }
    std::vector<T> row(static_cast<std::size_t>(grid.cols()));
    for (int r = 0; ok && r < grid.rows(); ++r) {
      std::memcpy(row.data(), &grid(r, 0), row.size() * sizeof(T));
      ok = TIFFWriteScanline(tif, row.data(), static_cast<std::uint32_t>(r), 0) == 1;
    }
    ok = ok && TIFFWriteDirectory(tif) == 1;
    XTIFFClose(tif);
    if (!ok) throw std::runtime_error(file.string() + ": cannot write the GeoTIFF (disk full?)");
  });
}

}  // namespace

int parse_epsg(const std::string& text, const std::string& what) {
  std::string prefix = text.substr(0, std::min<std::size_t>(5, text.size()));
  std::transform(prefix.begin(), prefix.end(), prefix.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  const std::string digits = text.size() > 5 ? text.substr(5) : "";
  const bool numeric = !digits.empty() && digits.size() <= 5 &&
                       std::all_of(digits.begin(), digits.end(),
                                   [](unsigned char c) { return std::isdigit(c) != 0; });
  const int code = numeric ? std::stoi(digits) : 0;
  if (prefix != "EPSG:" || !numeric || code < 1024 || code > 32766) {
    throw std::invalid_argument(what +
                                ": expected a CRS as EPSG:<code> with a code in 1024..32766 "
                                "(e.g. EPSG:32632), got '" +
                                text + "'");
  }
  return code;
}

void write_geotiff(const std::filesystem::path& file,
                   const Grid<float>& grid,
                   const GeoReference& geo) {
  write(file, grid, geo, true);
}

void write_geotiff(const std::filesystem::path& file,
                   const Grid<std::uint8_t>& grid,
                   const GeoReference& geo) {
  write(file, grid, geo, false);
}

}  // namespace undergrowth::apps
