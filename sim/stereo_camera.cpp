// sim::StereoCamera: the stereo pair's images, OpenCV's semi-global matching and the
// registration to the colour camera (sim/stereo_camera.h; the settings: docs/sensors.md).
#include "sim/stereo_camera.h"

#include <emmintrin.h>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "core/random.h"
#include "sim/depth_camera.h"
#include "sim/depth_camera_rng.h"
#include "sim/stereo_kernels.h"
#include "sim/surface_texture.h"

namespace cropsim::sim {

const SurfaceTexture& Texture() {
  static const SurfaceTexture texture;
  return texture;
}

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kBrightestDn = 230;  // auto exposure keeps the brightest 2 % below this [DN]

/// The projector's dots as a raster over its normalised image plane (x/z, y/z), two raster
/// pixels per IR pixel, 15 % wider than the camera's field so that the camera never sees the
/// pattern's border; mean 1 over the raster. Fixed per device (a diffractive element's).
struct DotPattern {
  int width = 0, height = 0;
  double scale = 0;  // raster pixels per unit of x/z
  double cx = 0, cy = 0;
  std::vector<float> values;
  /// Bilinear value at normalised (x, y); 0 outside the projector's field.
  float At(float x, float y) const {
    const float u = x * static_cast<float>(scale) + static_cast<float>(cx);
    const float v = y * static_cast<float>(scale) + static_cast<float>(cy);
    if (!(u >= 0 && v >= 0 && u < width - 1 && v < height - 1)) return 0;
    const int iu = static_cast<int>(u), iv = static_cast<int>(v);
    const float a = u - static_cast<float>(iu), b = v - static_cast<float>(iv);
    const float* p = &values[static_cast<size_t>(iv) * width + iu];
    return (1 - b) * ((1 - a) * p[0] + a * p[1]) + b * ((1 - a) * p[width] + a * p[width + 1]);
  }
};

std::shared_ptr<const DotPattern> MakePattern(const StereoParams& s) {
  auto pat = std::make_shared<DotPattern>();
  constexpr double kOver = 2.0, kMargin = 1.15;
  pat->scale = kOver * s.focal_px;
  pat->width = static_cast<int>(std::ceil(kOver * kMargin * s.width)) + 2;
  pat->height = static_cast<int>(std::ceil(kOver * kMargin * s.height)) + 2;
  pat->cx = 0.5 * (pat->width - 1), pat->cy = 0.5 * (pat->height - 1);
  pat->values.assign(static_cast<size_t>(pat->width) * pat->height, 0.0f);
  Rng rng(s.pattern_seed);
  const double area_ir_px2 = static_cast<double>(pat->width) * pat->height / (kOver * kOver);
  const int dots = static_cast<int>(std::lround(s.dot_density_per_px2 * area_ir_px2));
  const double sigma = s.dot_sigma_px * kOver;  // [raster px]
  const int reach = static_cast<int>(std::ceil(3 * sigma));
  for (int i = 0; i < dots; ++i) {
    const double du = rng.Uniform(0, pat->width), dv = rng.Uniform(0, pat->height);
    const float power = static_cast<float>(rng.Uniform(0.6, 1.4));  // dots differ in power
    const int u0 = static_cast<int>(du), v0 = static_cast<int>(dv);
    for (int v = std::max(0, v0 - reach); v <= std::min(pat->height - 1, v0 + reach); ++v)
      for (int u = std::max(0, u0 - reach); u <= std::min(pat->width - 1, u0 + reach); ++u) {
        const double r2 = (u - du) * (u - du) + (v - dv) * (v - dv);
        pat->values[static_cast<size_t>(v) * pat->width + u] +=
            power * static_cast<float>(std::exp(-0.5 * r2 / (sigma * sigma)));
      }
  }
  double sum = 0;
  for (float v : pat->values) sum += v;
  const float norm = sum > 0 ? static_cast<float>(pat->values.size() / sum) : 0.0f;
  for (float& v : pat->values) v *= norm;
  return pat;
}

/// One pattern per setting for the whole process (a trial builds a camera per look). With
/// blur_px > 0 the pattern as the lens blurs it (Gaussian σ blur_px IR px, two raster pixels
/// each): what the exposure meter samples instead of blurring its sparse image.
std::shared_ptr<const DotPattern> CachedPattern(const StereoParams& s, double blur_px) {
  static std::mutex mutex;
  static std::map<std::tuple<uint64_t, double, double, int, int, double, double>,
                  std::shared_ptr<const DotPattern>>
      cache;
  const auto key = std::make_tuple(s.pattern_seed, s.dot_density_per_px2, s.dot_sigma_px, s.width,
                                   s.height, s.focal_px, blur_px);
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[key];
  if (slot) return slot;
  if (blur_px <= 0) return slot = MakePattern(s);
  auto sharp = cache[std::make_tuple(s.pattern_seed, s.dot_density_per_px2, s.dot_sigma_px, s.width,
                                     s.height, s.focal_px, 0.0)];
  if (!sharp) sharp = MakePattern(s);
  auto blurred = std::make_shared<DotPattern>(*sharp);
  cv::Mat raster(blurred->height, blurred->width, CV_32FC1, blurred->values.data());
  const double sigma = 2.0 * blur_px;  // MakePattern's kOver raster pixels per IR pixel
  cv::GaussianBlur(raster, raster, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  return slot = blurred;
}

float Luma(const Eigen::Vector3f& rgb) {
  return 0.2126f * rgb.x() + 0.7152f * rgb.y() + 0.0722f * rgb.z();
}

/// CPU time of the calling thread [ms]: the phases' times stay honest on a shared machine.
double ThreadCpuMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

}  // namespace

SgbmParams StereoParams::Sgbm() const {
  SgbmParams p;
  p.num_disparities = num_disparities;
  p.block_size = block_size;
  p.p1 = 8 * block_size * block_size;
  p.p2 = 32 * block_size * block_size;
  p.disp12_max_diff = lr_max_diff_px;
  p.pre_filter_cap = pre_filter_cap;
  p.uniqueness_ratio = uniqueness_ratio;
  p.speckle_window = speckle_window_px;
  p.speckle_range = speckle_range_px;
  return p;
}

StereoParams StereoParams::ForModel(NoiseModel model) {
  StereoParams s;
  s.model = model;
  switch (model) {
    case NoiseModel::kD415:
      // 65° HFOV: f 1005 px at 1280 px is 502.5 px at 640; baseline 55 mm; a denser pattern
      // (the D415's projector spreads its dots over a narrower field than the D435's).
      s.focal_px = 502.5;
      s.baseline_m = 0.055;
      s.dot_density_per_px2 = 0.16;
      s.num_disparities = 96;  // min range f B / 95 ≈ 0.29 m
      s.min_range_m = 0.29;
      s.pattern_seed = 0x5eed0415;
      break;
    case NoiseModel::kCropsStereo:
      // Bac et al. 2014: one colour camera on a pneumatic slide, exposures 1 cm apart, flash.
      s.active = false;
      s.width = 0, s.height = 0, s.focal_px = 0;  // the colour camera's own
      s.baseline_m = 0.010;
      s.p_CL_m = Eigen::Vector3d::Zero();
      s.dot_density_per_px2 = 0;
      s.ambient_level = 0.3;  // daylight in the flash's units at 1 m
      s.flash_level = 1.0;
      s.num_disparities = 32;  // f B / 31 ≈ 0.2 m at f 615 px
      s.block_size = 9;        // passive texture wants a larger window
      s.min_range_m = 0.2;
      s.max_range_m = 2.0;
      s.subpixel_px = 0.3;  // what the matching gives on a leaf-textured plane (bench sensor)
      s.slide_time_s = 0.15;
      break;
    default:  // D435 (and the fallback): 87° HFOV, f 447 px at 848 px is 337 px at 640
      s.model = NoiseModel::kD435;
      break;
  }
  return s;
}

std::string StereoParams::Validate(const CameraIntrinsics& colour) const {
  std::ostringstream out;
  const int w = width > 0 ? width : colour.width;
  const double f = focal_px > 0 ? focal_px : colour.fx;
  if (!(baseline_m > 0 && baseline_m < 1))
    out << "key 'stereo.baseline_m': value " << baseline_m << " must be in (0, 1) m";
  else if (num_disparities < 16 || num_disparities % 16 != 0)
    out << "key 'stereo.num_disparities': value " << num_disparities
        << " must be a positive multiple of 16";
  else if (num_disparities + block_size >= w)
    out << "key 'stereo.num_disparities': value " << num_disparities << " (with block_size "
        << block_size << ") does not fit an image " << w << " px wide";
  else if (block_size < 1 || block_size % 2 == 0 || block_size > 21)
    out << "key 'stereo.block_size': value " << block_size << " must be odd in [1, 21]";
  else if (!(f > 0))
    out << "key 'stereo.focal_px': value " << f << " must be > 0";
  else if (!(dot_density_per_px2 >= 0 && dot_density_per_px2 <= 1))
    out << "key 'stereo.dot_density_per_px2': value " << dot_density_per_px2
        << " must be in [0, 1]";
  else if (!(ambient_level >= 0))
    out << "key 'stereo.ambient_level': value " << ambient_level << " must be >= 0";
  else if (!(slide_time_s >= 0 && slide_time_s <= 10))
    out << "key 'camera.slide_time_s': value " << slide_time_s << " must be in [0, 10] s";
  else if (!(min_range_m >= 0 && max_range_m > min_range_m))
    out << "key 'stereo.max_range_m': value " << max_range_m << " must be > min_range_m ("
        << min_range_m << ")";
  return out.str();
}

struct StereoCamera::Impl {
  CameraIntrinsics colour;
  StereoParams s;
  CameraIntrinsics K;  // the matching cameras' crop (the full imagers' when not cropped)
  int full_width = 0;  // the full imager's width [px] (pixel noise is keyed on its index)
  // The left image's columns the matching reads (the crop's last K_left.width): SGBM leaves a
  // crop's first num_disparities columns unmatched, so a metered crop (whose exposure does
  // not read the left image) renders them dark.
  CameraIntrinsics K_left;
  DepthCamera left, right;
  // A cropped pair meters its exposure on the whole left field as the device does: a sparse
  // left image (every 8th column), lit through the lens-blurred pattern.
  bool meter_sparse = false;
  CameraIntrinsics K_meter;
  DepthCamera meter;
  std::shared_ptr<const DotPattern> pattern, meter_pattern;
  std::vector<float> signal_meter;
  std::vector<float> xs;  // a row's ray slopes x/z
  std::unique_ptr<SgbmMatcher> sgbm;
  DepthCamera::Surfaces surfaces;
  std::vector<stereo_kernels::LightMaterial> materials;  // per primitive + 2 (Shade)
  std::vector<float> signal_left, signal_right;
  std::vector<uint64_t> bits;
  std::vector<float> normals;
  StereoImages images;

  Impl(const CameraIntrinsics& c, const StereoParams& p, const CameraIntrinsics& k,
       const CameraIntrinsics& kl, const CameraIntrinsics& km)
      : colour(c), s(p), K(k), K_left(kl), left(kl), right(k), K_meter(km), meter(km) {}

  // The left imager is the colour camera (same centre and pixels): its trace can be reused.
  bool left_is_colour = false;

  /// `traced`: a camera that has traced g at X_WX with these pixels already, or null.
  void Shade(const RenderGeometry& g, DepthCamera* cam, const CameraIntrinsics& Kx,
             const DotPattern* dots_pattern, const Eigen::Isometry3d& X_WX,
             const Eigen::Vector3d& p_LX, std::vector<float>* signal, int out_width,
             DepthCamera* traced = nullptr);
  double Expose() const;
  void Quantise(const std::vector<float>& signal, double gain, uint64_t key,
                std::vector<uint8_t>* out);
  void Match();
  void Register(DepthFrame* frame) const;
};

StereoCamera::StereoCamera(const CameraIntrinsics& colour, const StereoParams& params) {
  const std::string why = params.Validate(colour);
  if (!why.empty()) throw InputError(why);
  CameraIntrinsics K = colour;
  StereoParams s = params;
  if (s.width > 0) {
    K.width = s.width, K.height = s.height;
    K.fx = K.fy = s.focal_px;
    K.cx = 0.5 * (s.width - 1), K.cy = 0.5 * (s.height - 1);
  } else {
    s.width = K.width, s.height = K.height, s.focal_px = K.fx;
  }
  K.near_m = 0.01, K.far_m = 100;  // the matching cameras see everything; ranges apply later
  // The colour image's corners seen from the left imager at the nearest depth the sensor
  // ranges (the most parallax) and at infinity bound what registration can keep.
  double umin = K.width, umax = 0, vmin = K.height, vmax = 0;
  const double z_near = std::max({s.min_range_m, colour.near_m, 0.05});
  for (double uc : {-0.5, colour.width - 0.5})
    for (double vc : {-0.5, colour.height - 0.5})
      for (double z : {z_near, 1e6}) {
        const Eigen::Vector3d p_L = z * colour.Ray(uc, vc) - s.p_CL_m;
        const double u = K.fx * p_L.x() / p_L.z() + K.cx, v = K.fy * p_L.y() / p_L.z() + K.cy;
        umin = std::min(umin, u), umax = std::max(umax, u);
        vmin = std::min(vmin, v), vmax = std::max(vmax, v);
      }
  // A margin for the matching window, the subpixel fit and the semi-global paths to settle;
  // to the left the search range too (a crop's first num_disparities columns have no match).
  constexpr int kMarginPx = 16;
  const int full_w = K.width, full_h = K.height;
  const int fu0 = std::clamp(static_cast<int>(std::floor(umin)), 0, full_w);
  const int fu1 = std::clamp(static_cast<int>(std::ceil(umax)) + 1, fu0, full_w);
  const int fv0 = std::clamp(static_cast<int>(std::floor(vmin)), 0, full_h);
  const int fv1 = std::clamp(static_cast<int>(std::ceil(vmax)) + 1, fv0, full_h);
  int u0 = 0, u1 = full_w, v0 = 0, v1 = full_h;
  if (s.crop_to_colour) {
    u0 = std::max(0, fu0 - kMarginPx - s.num_disparities);
    u1 = std::min(full_w, fu1 + kMarginPx);
    v0 = std::max(0, fv0 - kMarginPx);
    v1 = std::min(full_h, fv1 + kMarginPx);
  }
  CameraIntrinsics crop = K;
  crop.width = u1 - u0, crop.height = v1 - v0;
  crop.cx -= u0, crop.cy -= v0;
  // The meter's camera: every 8th column and every 2nd row of the full left imager
  // (u = 8 u', v = 2 v').
  CameraIntrinsics km = K;
  km.width = (full_w + 7) / 8, km.fx = K.fx / 8, km.cx = K.cx / 8;
  km.height = (full_h + 1) / 2, km.fy = K.fy / 2, km.cy = K.cy / 2;
  // SGBM reads left columns from num_disparities − 2 on (its prefilter's and cost's
  // neighbours), the subpixel fit from num_disparities − 2, and the lens blur (a Gaussian of
  // 4 σ reach) needs that much more: rendered from num_disparities − 4 − 4 σ on (2 to spare).
  CameraIntrinsics crop_left = crop;
  const bool metered = crop.width < full_w || crop.height < full_h;
  if (metered) {
    const int skip = std::clamp(s.num_disparities - 4 - static_cast<int>(std::ceil(4 * s.blur_px)),
                                0, std::max(0, crop.width - 1));
    crop_left.width -= skip;
    crop_left.cx -= skip;
  }
  impl_ = std::make_unique<Impl>(colour, s, crop, crop_left, km);
  impl_->full_width = full_w;
  impl_->images.u0 = u0, impl_->images.v0 = v0;
  impl_->images.intrinsics = crop;
  impl_->meter_sparse = metered;
  impl_->left_is_colour = s.p_CL_m.isZero() && crop.width == colour.width &&
                          crop.height == colour.height && crop.fx == colour.fx &&
                          crop.fy == colour.fy && crop.cx == colour.cx && crop.cy == colour.cy;
  if (s.active) {
    impl_->pattern = CachedPattern(s, 0);
    if (impl_->meter_sparse) impl_->meter_pattern = CachedPattern(s, s.blur_px);
  }
  impl_->sgbm = std::make_unique<SgbmMatcher>(s.Sgbm());
}

StereoCamera::~StereoCamera() = default;
StereoCamera::StereoCamera(StereoCamera&&) noexcept = default;
StereoCamera& StereoCamera::operator=(StereoCamera&&) noexcept = default;

const StereoParams& StereoCamera::params() const { return impl_->s; }
const StereoImages& StereoCamera::images() const { return impl_->images; }

Eigen::Isometry3d StereoCamera::LeftPose(const Eigen::Isometry3d& X_WC) const {
  return X_WC * Eigen::Translation3d(impl_->s.p_CL_m);
}

/// The light reaching each pixel of the camera at X_WX, whose centre sits at p_LX in the
/// left frame: albedo × texture × (projector dots or flash, falling with distance², plus
/// ambient light modulated by the sun's incidence). Units: the projector's (or flash's)
/// level at 1 m.
void StereoCamera::Impl::Shade(const RenderGeometry& g, DepthCamera* cam, const CameraIntrinsics& K,
                               const DotPattern* dots_pattern, const Eigen::Isometry3d& X_WX,
                               const Eigen::Vector3d& p_LX, std::vector<float>* signal,
                               int out_width, DepthCamera* traced) {
  const double t0 = ThreadCpuMs();
  if (traced)
    traced->SurfacesOfLastTrace(g, X_WX, &surfaces);
  else
    cam->TraceSurfaces(g, X_WX, &surfaces);
  const double t1 = ThreadCpuMs();
  images.timing.trace_ms += t1 - t0;
  const int W = K.width, H = K.height;
  // The image `out_width` wide with this camera's pixels from column out_u0 on; the columns
  // before it stay dark (nothing reads them).
  const int out_u0 = out_width - W;
  signal->resize(static_cast<size_t>(out_width) * H);
  if (out_u0 > 0)
    for (int v = 0; v < H; ++v)
      std::fill_n(signal->begin() + static_cast<ptrdiff_t>(v) * out_width, out_u0, 0.0f);
  const Eigen::Vector3f sun_X = (X_WX.linear().transpose() * g.sun_direction_W).cast<float>();
  stereo_kernels::LightSetup L;
  L.active = s.active;
  // Ambient light scales with the sun (the colour renderer's 0.5 is the nominal level).
  L.ambient = static_cast<float>(s.ambient_level * g.sun_level / 0.5);
  // In float: the light needs no more (the image is rounded to 8 bits).
  const Eigen::Vector3f p_PX = (p_LX - s.p_LP_m).cast<float>();  // centre from the projector
  L.projector = static_cast<float>(s.projector_level);
  L.flash = static_cast<float>(s.flash_level);
  for (int i = 0; i < 3; ++i) L.p_PX[i] = p_PX[i], L.sun_X[i] = sun_X[i];
  if (dots_pattern) {
    L.dots = dots_pattern->values.data();
    L.dots_width = dots_pattern->width, L.dots_height = dots_pattern->height;
    L.dots_scale = static_cast<float>(dots_pattern->scale);
    L.dots_cx = static_cast<float>(dots_pattern->cx);
    L.dots_cy = static_cast<float>(dots_pattern->cy);
  }
  L.lattice = Texture().lattice();
  // Each material's response once per image instead of once per pixel (the same floats:
  // the texture's 1 / spacing and seed offsets as SurfaceTexture forms them).
  materials.resize(g.primitives.size() + 2);
  auto response = [this](const Material& m) {
    stereo_kernels::LightMaterial r;
    r.albedo = s.active ? m.ir_albedo : Luma(m.rgb);
    r.amplitude = m.texture_amplitude;
    r.inv_scale = 1.0f / m.texture_scale_m;
    r.offset[0] = static_cast<float>(m.texture_seed & 15u);
    r.offset[1] = static_cast<float>((m.texture_seed >> 4) & 15u);
    r.offset[2] = static_cast<float>((m.texture_seed >> 8) & 15u);
    r.specular = m.specular;
    return r;
  };
  materials[0] = response(g.ground_material);
  for (size_t i = 0; i < g.primitives.size(); ++i)
    materials[i + 2] = response(g.primitives[i].material);
  L.materials = materials.data();
  xs.resize(W);
  for (int u = 0; u < W; ++u) xs[u] = static_cast<float>((u - K.cx) / K.fx);
  const bool avx2 = CpuHasAvx2();
  for (int v = 0; v < H; ++v) {
    const float y = static_cast<float>((v - K.cy) / K.fy);
    float* out = signal->data() + static_cast<size_t>(v) * out_width + out_u0;
    const size_t k0 = static_cast<size_t>(v) * W;
    if (avx2)
      stereo_kernels::LightRowAvx2(L, surfaces, k0, W, xs.data(), y, out);
    else
      stereo_kernels::LightRowScalar(L, surfaces, k0, W, xs.data(), y, out);
  }
  images.timing.light_ms += ThreadCpuMs() - t1;
}

/// Auto exposure: the gain that puts the mean of the left image's lit pixels (the sky through
/// the roof returns nothing and would drive the gain up) at the target, at most so that the
/// brightest 2 % stay below saturation (a near fruit washed out to 255 has no texture left to
/// match), capped at max_gain_dn.
double StereoCamera::Impl::Expose() const {
  // Every 8th pixel of each row of the whole left field; a crop's sparse meter image: of
  // every 2nd row (19 200 samples at 640 × 480).
  std::vector<float> lit;
  const std::vector<float>& x = meter_sparse ? signal_meter : signal_left;
  const size_t step = meter_sparse ? 1 : 8;
  lit.reserve(x.size() / step + 1);
  for (size_t k = 0; k < x.size(); k += step)
    if (x[k] > 0) lit.push_back(x[k]);
  if (lit.empty()) return s.max_gain_dn;
  double sum = 0;
  for (float x : lit) sum += x;
  const size_t top = lit.size() - 1 - lit.size() / 50;
  std::nth_element(lit.begin(), lit.begin() + top, lit.end());
  double gain = std::min(s.max_gain_dn, s.target_mean_dn * lit.size() / sum);
  if (lit[top] > 0) gain = std::min(gain, kBrightestDn / lit[top]);
  return gain;
}

/// gain · signal + shot and read noise, rounded to 8 bits (saturating). Pixel k's normal is
/// drawn from the counter-based stream of (key, k): the same key gives the same image.
void StereoCamera::Impl::Quantise(const std::vector<float>& signal, double gain, uint64_t key,
                                  std::vector<uint8_t>* out) {
  const int W = K.width, H = K.height;
  out->resize(signal.size());
  bits.resize(W);
  normals.resize(W);
  const float g = static_cast<float>(gain),
              read2 = static_cast<float>(s.read_noise_dn * s.read_noise_dn);
  const float shot = static_cast<float>(s.dn_per_electron);
  for (int v = 0; v < H; ++v) {
    const size_t row = static_cast<size_t>(v) * W;
    // Keyed on the full imager's pixel index: a crop draws the same noise as the whole.
    const size_t full_row =
        static_cast<size_t>(v + images.v0) * full_width + static_cast<size_t>(images.u0);
    // NormalsFromBits takes pixels 2i and 2i + 1 from pixel 2i's draw (an odd last pixel, at
    // an even index, from its own): the odd pixels' draws would not be read.
    for (int u = 0; u < W; u += 2) bits[u] = PixelBits(key, full_row + u, kAxialStream);
    NormalsFromBits(bits.data(), normals.data(), W);
    // Raw pointers: a store through uint8_t* may alias anything, which would reload every
    // vector's data pointer per pixel and keep the loop scalar.
    const float* __restrict x_in = signal.data() + row;
    const float* __restrict z = normals.data();
    uint8_t* __restrict dst = out->data() + row;
    for (int u = 0; u < W; ++u) {
      const float dn = g * x_in[u];
      const float x = dn + std::sqrt(read2 + shot * dn) * z[u];
      // Round half to even as std::nearbyint does (the default rounding mode) without its
      // library call: adding 1.5 · 2²³ leaves no fraction bits for |x| ≤ 256.
      const float y = std::min(std::max(x, -1.0f), 256.0f);
      const float rounded = (y + 0x1.8p23f) - 0x1.8p23f;
      dst[u] = static_cast<uint8_t>(static_cast<int>(std::min(std::max(rounded, 0.0f), 255.0f)));
    }
  }
}

/// Refines an integer-near disparity by the equiangular fit of SAD costs at D − 1, D, D + 1
/// over a 5 × 5 window (Shimizu & Okutomi: the fit that suits absolute differences). SGBM's
/// own parabola on its aggregated costs locks to whole pixels (a plane at a fractional
/// disparity came out 0.2 px off, 3 mm at 0.5 m); this keeps SGBM's choice and its checks
/// and replaces only the fraction. Near a half-pixel disparity SGBM's rounded choice is often
/// the neighbour of the SAD minimum: the fit then moves one step to the minimum (keeping
/// SGBM's fraction there instead mixed its pixel-locked values into the plane and doubled its
/// RMS at 39.5 px, the D415 at 0.7 m). SGBM's value where no SAD minimum is within a step.
/// `step` false (passive stereo): a 5 × 5 SAD on a smooth texture is too noisy to overrule
/// SGBM's choice (the CROPS camera's RMS on a textured wall doubled when it did).
float EquiangularSubpixel(const uint8_t* l, const uint8_t* r, int W, int H, int u, int v, double d,
                          bool step) {
  constexpr int kR = 2;
  if (v < kR || v >= H - kR || u < kR || u >= W - kR) return kNaN;
  // std::lround(d) for d ≥ 0 without its library call: floor(d + 0.5), exact for the matcher's
  // sixteenths.
  int D = static_cast<int>(d + 0.5);
  if (u - D - 2 - kR < 0 || D < 2) return kNaN;
  // Per row, 8 bytes of the left image ending at u + 2 (its 5 × 5 window in the top five)
  // and 8 of the right starting at u − D − 3: the windows at D + 1, D and D − 1 are its bytes
  // 0–4, 1–5 and 2–6. _mm_sad_epu8 sums the absolute differences of the five kept bytes
  // (the integers the scalar loop summed; both images' loads stay inside their rows).
  auto load8 = [](const uint8_t* p) {
    uint64_t x;
    std::memcpy(&x, p, 8);
    return x;
  };
  constexpr uint64_t kFive = 0xffffffffffull;
  auto costs_scalar = [&](int D, int* c) {
    c[0] = c[1] = c[2] = 0;
    for (int j = -kR; j <= kR; ++j) {
      const uint8_t* lr = l + static_cast<size_t>(v + j) * W + u;
      const uint8_t* rr = r + static_cast<size_t>(v + j) * W + u - D;
      for (int i = -kR; i <= kR; ++i) {
        const int a = lr[i];
        c[0] += std::abs(a - rr[i + 1]);  // disparity D − 1
        c[1] += std::abs(a - rr[i]);
        c[2] += std::abs(a - rr[i - 1]);  // disparity D + 1
      }
    }
  };
  auto costs = [&](int D, int* c) {
    if (u - D + 4 >= W) return costs_scalar(D, c);  // the 8 right bytes would leave the row
    __m128i s0 = _mm_setzero_si128(), s1 = s0, s2 = s0;
    for (int j = -kR; j <= kR; ++j) {
      const size_t row = static_cast<size_t>(v + j) * W;
      const __m128i a = _mm_cvtsi64_si128(static_cast<int64_t>(load8(l + row + u - 5) >> 24));
      const uint64_t b = load8(r + row + u - D - 3);
      s2 = _mm_add_epi64(s2, _mm_sad_epu8(a, _mm_cvtsi64_si128(static_cast<int64_t>(b & kFive))));
      s1 = _mm_add_epi64(
          s1, _mm_sad_epu8(a, _mm_cvtsi64_si128(static_cast<int64_t>((b >> 8) & kFive))));
      s0 = _mm_add_epi64(
          s0, _mm_sad_epu8(a, _mm_cvtsi64_si128(static_cast<int64_t>((b >> 16) & kFive))));
    }
    c[0] = _mm_cvtsi128_si32(s0);  // disparity D − 1
    c[1] = _mm_cvtsi128_si32(s1);
    c[2] = _mm_cvtsi128_si32(s2);  // disparity D + 1
  };
  int c[3];
  costs(D, c);
  if (!step) {
  } else if (c[0] < c[1] && c[0] <= c[2]) {
    costs(--D, c);  // the minimum is one step nearer zero disparity
  } else if (c[2] < c[1]) {
    costs(++D, c);  // … or one step further
  }
  if (c[1] > c[0] || c[1] > c[2]) return static_cast<float>(d);  // no minimum within a step
  const int rise = std::max(c[0], c[2]) - c[1];
  if (rise <= 0) return static_cast<float>(d);
  return static_cast<float>(D + 0.5 * (c[0] - c[2]) / rise);
}

/// Semi-global matching; disparity in px (NaN: none) and depth in L.
void StereoCamera::Impl::Match() {
  const int W = K.width, H = K.height;
  images.disparity16.resize(static_cast<size_t>(W) * H);
  const double t0 = ThreadCpuMs();
  // fixed point, 1/16 px; invalid: (minDisparity − 1) · 16
  sgbm->Compute(images.left.data(), images.right.data(), W, H, images.disparity16.data());
  const double t1 = ThreadCpuMs();
  images.engine = sgbm->last_engine();
  images.timing.sgbm_ms = t1 - t0;
  images.disparity_px.resize(static_cast<size_t>(W) * H);
  images.depth_left_m.resize(images.disparity_px.size());
  const double fB = K.fx * s.baseline_m;
  for (int v = 0; v < H; ++v) {
    const int16_t* d = images.disparity16.data() + static_cast<size_t>(v) * W;
    for (int u = 0; u < W; ++u) {
      const size_t k = static_cast<size_t>(v) * W + u;
      if (d[u] <= 0) {
        images.disparity_px[k] = kNaN;
        continue;
      }
      images.disparity_px[k] = EquiangularSubpixel(images.left.data(), images.right.data(), W, H, u,
                                                   v, d[u] / 16.0, s.active);
    }
  }
  // z = f B / d in a loop of its own, which vectorises (its divisions were half the fit's time
  // inline); NaN disparities give NaN depths, as they did.
  const float* __restrict disparity = images.disparity_px.data();
  float* __restrict depth = images.depth_left_m.data();
  const double z_min = s.min_range_m, z_max = s.max_range_m;
  for (size_t k = 0; k < images.disparity_px.size(); ++k) {
    const double z = fB / static_cast<double>(disparity[k]);
    depth[k] = z >= z_min && z <= z_max ? static_cast<float>(z) : kNaN;
  }
  images.timing.subpixel_ms = ThreadCpuMs() - t1;
}

/// Each left pixel's footprint at its depth, projected into the colour camera and z-buffered
/// (librealsense's alignment): pixels whose centre it covers take its depth.
void StereoCamera::Impl::Register(DepthFrame* frame) const {
  const CameraIntrinsics& C = colour;
  if (left_is_colour) {
    // The left imager is the colour camera (CROPS): a pixel's footprint, its quarter pixel of
    // overlap included, spans u ± 0.75 and so covers its own centre only; the splat below
    // would keep each pixel's own depth (test CropsCamerasRegistrationIsTheSplatsIdentity).
    for (size_t k = 0; k < frame->depth_m.size(); ++k) {
      const float z = images.depth_left_m[k];
      frame->depth_m[k] = z > 0 && z > C.near_m && z <= C.far_m ? z : kNaN;
    }
    return;
  }
  if (CpuHasAvx2())
    stereo_kernels::SplatAvx2(K, C, s.p_CL_m, images.depth_left_m.data(), frame->depth_m.data());
  else
    stereo_kernels::SplatScalar(K, C, s.p_CL_m, images.depth_left_m.data(), frame->depth_m.data());
}

void StereoCamera::Render(const RenderGeometry& first, const RenderGeometry* second,
                          const Eigen::Isometry3d& X_WC, uint64_t key, DepthFrame* frame,
                          DepthCamera* colour) {
  Impl& m = *impl_;
  CROPSIM_CHECK(frame->depth_m.size() == static_cast<size_t>(m.colour.width) * m.colour.height,
                "StereoCamera::Render: the frame's depth image is not the colour camera's size");
  const Eigen::Isometry3d X_WL = LeftPose(X_WC);
  const Eigen::Vector3d p_LR(m.s.baseline_m, 0, 0);
  m.images.timing = StereoTiming{};
  m.Shade(first, &m.left, m.K_left, m.pattern.get(), X_WL, Eigen::Vector3d::Zero(), &m.signal_left,
          m.K.width, m.left_is_colour ? colour : nullptr);
  m.Shade(second ? *second : first, &m.right, m.K, m.pattern.get(),
          X_WL * Eigen::Translation3d(p_LR), p_LR, &m.signal_right, m.K.width);
  if (m.meter_sparse)
    m.Shade(first, &m.meter, m.K_meter, m.meter_pattern.get(), X_WL, Eigen::Vector3d::Zero(),
            &m.signal_meter, m.K_meter.width);
  m.images.width = m.K.width, m.images.height = m.K.height;
  const double t0 = ThreadCpuMs();
  if (m.s.blur_px > 0)
    for (std::vector<float>* signal : {&m.signal_left, &m.signal_right}) {
      cv::Mat img(m.K.height, m.K.width, CV_32FC1, signal->data());
      cv::GaussianBlur(img, img, cv::Size(0, 0), m.s.blur_px, m.s.blur_px, cv::BORDER_REPLICATE);
    }
  m.images.gain_dn = m.Expose();  // one exposure for both imagers, as the D4xx and a slide
  m.Quantise(m.signal_left, m.images.gain_dn, key, &m.images.left);
  m.Quantise(m.signal_right, m.images.gain_dn, key ^ 0x52494748544e4f49ull, &m.images.right);
  m.images.timing.sensor_ms = ThreadCpuMs() - t0;
  m.Match();
  const double t1 = ThreadCpuMs();
  m.Register(frame);
  m.images.timing.register_ms = ThreadCpuMs() - t1;
}

void SetOpenCvThreads(int threads) { cv::setNumThreads(threads); }

}  // namespace cropsim::sim
