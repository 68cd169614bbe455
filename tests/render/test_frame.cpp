// Stick-figure frames, checked on their pixels: where the figure is, which colour each leg has,
// what the decorations show, that both GL backends agree and that threads do not interfere.
#include <gtest/gtest.h>

#include <latch>
#include <thread>

#include "render/render.hpp"
#include "render/style.hpp"
#include "tests/render/render_test_support.hpp"
#include "tests/render/synthetic_trajectory.hpp"

namespace gaitsynth::render {
namespace {

using namespace testing;

class Frame : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    trajectory_ = new nlohmann::json(synthetic_trajectory());
    scene_ = new GaitScene(gait_scene_from_json(*trajectory_));
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete trajectory_;
  }
  static const GaitScene& scene() { return *scene_; }

  // frames spread over the phases: start of SS a, mid SS a, DS, mid SS b, the last sample
  static std::vector<std::size_t> frames() {
    const auto& p = scene().phases;
    return {0, (p[0].first + p[0].last) / 2, (p[1].first + p[1].last) / 2, (p[2].first + p[2].last) / 2,
            scene().samples.size() - 1};
  }

  static nlohmann::json* trajectory_;
  static GaitScene* scene_;
};
nlohmann::json* Frame::trajectory_ = nullptr;
GaitScene* Frame::scene_ = nullptr;

TEST_F(Frame, FigureBoundingBoxIsTheProjectionOfTheTrajectoryPoints) {
  RenderOptions options;
  options.decorations = false;  // the figure alone on the background
  for (const std::size_t k : frames()) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const Image image = render_frame(scene(), k, options);
    const Box box = bounding_box(image, [](auto p) { return distance(p, style::kBackground) > 8; });
    ASSERT_FALSE(box.empty());

    // expected: every drawn point's disc, projected with the frame's camera
    const GaitSample& s = scene().samples[k];
    const FrameCamera camera = frame_camera(scene(), k, options.width, options.height);
    const double r = style::link_radius(camera.scale), rj = style::joint_radius(camera.scale);
    const std::pair<Vec2, double> discs[] = {{s.hip, rj},    {s.knees[0], rj}, {s.knees[1], rj},
                                             {s.feet[0], r}, {s.feet[1], r},   {s.torso_top, 1.15 * r}};
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (const auto& [p, radius] : discs) {
      const Vec2 q = camera.to_pixel(p);
      x0 = std::min(x0, q.x - radius), x1 = std::max(x1, q.x + radius);
      y0 = std::min(y0, q.y - radius), y1 = std::max(y1, q.y + radius);
    }
    // a pixel is touched when its centre is within radius + 0.5 px: its index runs from
    // edge − 0.5 px (low side) to edge − 0.5 px (high side), ±0.5
    EXPECT_NEAR(box.x0, x0 - 0.5, 1.0);
    EXPECT_NEAR(box.x1, x1 - 0.5, 1.0);
    EXPECT_NEAR(box.y0, y0 - 0.5, 1.0);
    EXPECT_NEAR(box.y1, y1 - 0.5, 1.0);
  }
}

TEST_F(Frame, EachLegHasItsColourWhereTheLegIsAndNowhereElse) {
  const RenderOptions options;
  int checked = 0;
  for (const std::size_t k : frames()) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const Image image = render_frame(scene(), k, options);
    const GaitSample& s = scene().samples[k];
    const FrameCamera camera = frame_camera(scene(), k, options.width, options.height);
    const double r = style::link_radius(camera.scale);
    const auto px = [&](Vec2 p) { return camera.to_pixel(p); };
    const auto segments = [&](std::size_t leg) {
      return std::vector<std::pair<Vec2, Vec2>>{{px(s.hip), px(s.knees[leg])}, {px(s.knees[leg]), px(s.feet[leg])}};
    };
    const auto near_leg = [&](std::size_t leg, Vec2 p, double margin) {
      for (const auto& [a, b] : segments(leg))
        if (segment_distance(p, a, b) <= margin) return true;
      return false;
    };
    for (const std::size_t leg : {kLegA, kLegB}) {
      const Rgba colour = style::leg_colour(leg), other = style::leg_colour(1 - leg);
      for (const auto& [a, b] : segments(leg)) {
        // the middle of each link, and a point either side of its axis
        const Vec2 m{0.5 * (a.x + b.x), 0.5 * (a.y + b.y)};
        const double len = std::hypot(b.x - a.x, b.y - a.y);
        const Vec2 n{-(b.y - a.y) / len, (b.x - a.x) / len};
        for (const double off : {0.0, -0.5 * r, 0.5 * r}) {
          const Vec2 p{m.x + off * n.x, m.y + off * n.y};
          // leg b is drawn first: skip points the other leg or the torso covers
          if (leg == kLegB && near_leg(kLegA, p, r + 2)) continue;
          if (segment_distance(p, px(s.hip), px(s.torso_top)) <= 1.15 * r + 2) continue;
          const int x = static_cast<int>(std::floor(p.x)), y = static_cast<int>(std::floor(p.y));
          EXPECT_TRUE(is(image, x, y, colour, 2)) << "leg " << leg << " at " << x << "," << y;
          EXPECT_FALSE(is(image, x, y, other, 40));
          ++checked;
        }
      }
      // and that colour, exactly, appears nowhere between the text band and the ground but on that leg
      for (int y = static_cast<int>(0.13 * options.height); y < static_cast<int>(camera.ground_px) - 1; ++y)
        for (int x = 0; x < options.width; ++x)
          if (is(image, x, y, colour, 2)) {
            ASSERT_TRUE(near_leg(leg, {x + 0.5, y + 0.5}, r + 1.0)) << x << "," << y;
          }
    }
  }
  EXPECT_GE(checked, 40);
}

TEST_F(Frame, DecorationsShowGroundContactsCentreOfMassAndText) {
  const RenderOptions options;
  const std::size_t k = (scene().phases[0].first + scene().phases[0].last) / 2;  // mid SS on leg a
  const Image image = render_frame(scene(), k, options);
  const GaitSample& s = scene().samples[k];
  const FrameCamera camera = frame_camera(scene(), k, options.width, options.height);
  const double r = style::link_radius(camera.scale);
  // the ground line runs across the image
  const int ground = static_cast<int>(std::floor(camera.ground_px));
  int on_line = 0;
  for (int x = 0; x < options.width; ++x) on_line += is(image, x, ground, style::kGroundLine, 40);
  EXPECT_GT(on_line, 0.9 * options.width);
  // a wedge in the stance leg's colour under the stance foot, none under the swing foot
  const Vec2 stance = camera.to_pixel(s.feet[kLegA]), swing = camera.to_pixel(s.feet[kLegB]);
  EXPECT_TRUE(is(image, static_cast<int>(stance.x), static_cast<int>(camera.ground_px + 2 * r), style::kLegA, 3));
  EXPECT_FALSE(is(image, static_cast<int>(swing.x), static_cast<int>(camera.ground_px + 2 * r), style::kLegB, 40));
  // the CoM ring
  const Vec2 com = camera.to_pixel(s.com);
  EXPECT_TRUE(
      is(image, static_cast<int>(std::floor(com.x + 1.5 * r)), static_cast<int>(std::floor(com.y)), style::kCom, 60));
  // text in the top-left band, and it changes with time
  const auto text_pixels = [&](const Image& im) {
    std::vector<std::uint8_t> band;
    for (int y = 0; y < static_cast<int>(0.13 * im.height); ++y)
      for (int x = 0; x < im.width / 2; ++x) band.push_back(distance(im.at(x, y), style::kText) < 60);
    return band;
  };
  const auto band = text_pixels(image);
  EXPECT_GT(std::count(band.begin(), band.end(), 1), 150);
  EXPECT_NE(band, text_pixels(render_frame(scene(), k + 7, options)));
}

TEST_F(Frame, PngDecodesToTheRenderedImage) {
  const RenderOptions options;
  const Image image = render_frame(scene(), 30, options);
  const Image decoded = decode_png(render_frame_png(*trajectory_, 30, options));
  ASSERT_EQ(decoded.width, options.width);
  ASSERT_EQ(decoded.height, options.height);
  EXPECT_EQ(compare(image, decoded).max_channel, 0);
}

TEST_F(Frame, OsMesaAndEglDrawTheSameImage) {
  std::string reason;
  if (!backend_available(Backend::egl, &reason)) GTEST_SKIP() << "EGL surfaceless is not available here: " << reason;
  RenderOptions osmesa, egl;
  egl.backend = Backend::egl;
  for (const std::size_t k : {std::size_t{0}, std::size_t{130}}) {
    const Image a = render_frame(scene(), k, osmesa), b = render_frame(scene(), k, egl);
    // not vacuous: both really drew the figure
    for (const Image* im : {&a, &b})
      EXPECT_GT(count_pixels(*im, [](auto p) { return distance(p, style::kLegA) <= 2; }), 500u);
    const Difference d = compare(a, b);
    EXPECT_LE(d.max_channel, 2);
    EXPECT_LT(d.fraction_differing, 0.001);
  }
  const Image a = render_plot("joints", *trajectory_, osmesa), b = render_plot("joints", *trajectory_, egl);
  EXPECT_LE(compare(a, b).max_channel, 2);
  EXPECT_LT(compare(a, b).fraction_differing, 0.001);
}

TEST_F(Frame, OneThreadCanSwitchBetweenBackends) {
  std::string reason;
  if (!backend_available(Backend::egl, &reason)) GTEST_SKIP() << "EGL surfaceless is not available here: " << reason;
  RenderOptions osmesa, egl;
  egl.backend = Backend::egl;
  const Image first = render_frame(scene(), 40, osmesa);
  const Image other = render_frame(scene(), 40, egl);
  const Image again = render_frame(scene(), 40, osmesa);
  EXPECT_EQ(compare(first, again).max_channel, 0);
  EXPECT_LE(compare(first, other).max_channel, 2);
}

// Each thread renders its own trajectory many times while the other does the same; every image
// must equal the one rendered alone beforehand.
void render_concurrently(Backend first_backend, Backend second_backend) {
  SyntheticGait tall, short_steps;
  short_steps.step_length = 0.22;
  short_steps.hip_height = 0.7;
  short_steps.torso_lean = 0.2;
  const GaitScene a = gait_scene_from_json(synthetic_trajectory(tall));
  const GaitScene b = gait_scene_from_json(synthetic_trajectory(short_steps));
  RenderOptions oa, ob;
  oa.backend = first_backend;
  ob.backend = second_backend;
  ob.width = 400;
  ob.height = 300;
  const Image reference_a = render_frame(a, 50, oa), reference_b = render_frame(b, 50, ob);
  ASSERT_NE(compare(reference_a, render_frame(b, 50, oa)).max_channel, 0);  // the two really differ

  std::vector<int> mismatches(2, 0);
  std::latch start(2);
  const auto worker = [&](int id) {
    // each thread makes its context first, then both render at the same time
    std::string reason;
    const bool ready = backend_available(id == 0 ? first_backend : second_backend, &reason);
    start.arrive_and_wait();
    if (!ready) {
      ADD_FAILURE() << reason;
      return;
    }
    for (int i = 0; i < 20; ++i) {
      const Image im = id == 0 ? render_frame(a, 50, oa) : render_frame(b, 50, ob);
      mismatches[id] += compare(im, id == 0 ? reference_a : reference_b).max_channel > 2;
    }
  };
  std::thread t0(worker, 0), t1(worker, 1);
  t0.join();
  t1.join();
  EXPECT_EQ(mismatches[0], 0);
  EXPECT_EQ(mismatches[1], 0);
}

TEST_F(Frame, TwoThreadsRenderingDifferentTrajectoriesBothGetTheirImage) {
  render_concurrently(Backend::osmesa, Backend::osmesa);
}

TEST_F(Frame, TwoThreadsOnDifferentBackendsBothGetTheirImage) {
  std::string reason;
  if (!backend_available(Backend::egl, &reason)) GTEST_SKIP() << "EGL surfaceless is not available here: " << reason;
  render_concurrently(Backend::osmesa, Backend::egl);
  render_concurrently(Backend::egl, Backend::egl);
}

TEST(Backend, NamesAndDescriptions) {
  EXPECT_EQ(parse_backend("osmesa"), Backend::osmesa);
  EXPECT_EQ(parse_backend("egl"), Backend::egl);
  EXPECT_EQ(backend_name(Backend::egl), "egl");
  EXPECT_THROW(parse_backend("glx"), FieldError);
  std::string reason;
  ASSERT_TRUE(backend_available(Backend::osmesa, &reason)) << reason;
  EXPECT_NE(backend_description(Backend::osmesa).find("Mesa"), std::string::npos);
}

}  // namespace
}  // namespace gaitsynth::render
