// The animation, decoded with giflib: frame count, size, delays, loop, and what the frames show.
#include <gif_lib.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>

#include "render/render.hpp"
#include "render/style.hpp"
#include "tests/render/render_test_support.hpp"
#include "tests/render/synthetic_trajectory.hpp"

namespace gaitsynth::render {
namespace {

using namespace testing;

struct Reader {
  const std::vector<std::uint8_t>* bytes;
  std::size_t at = 0;
};

int read_bytes(GifFileType* gif, GifByteType* out, int n) {
  auto* r = static_cast<Reader*>(gif->UserData);
  const int k = static_cast<int>(std::min<std::size_t>(n, r->bytes->size() - r->at));
  std::memcpy(out, r->bytes->data() + r->at, k);
  r->at += k;
  return k;
}

struct GifCloser {
  void operator()(GifFileType* gif) const {
    int error = 0;
    DGifCloseFile(gif, &error);
  }
};
using GifPtr = std::unique_ptr<GifFileType, GifCloser>;

GifPtr slurp(const std::vector<std::uint8_t>& bytes, Reader& reader) {
  reader.bytes = &bytes;
  int error = 0;
  GifPtr gif(DGifOpen(&reader, read_bytes, &error));
  EXPECT_TRUE(gif) << GifErrorString(error);
  if (gif) {
    EXPECT_EQ(DGifSlurp(gif.get()), GIF_OK) << GifErrorString(gif->Error);
  }
  return gif;
}

// The canvas after each frame, composited the way a viewer does (disposal: keep).
std::vector<Image> composite(GifFileType* gif) {
  std::vector<Image> frames;
  Image canvas;
  canvas.width = gif->SWidth;
  canvas.height = gif->SHeight;
  canvas.rgba.assign(static_cast<std::size_t>(canvas.width) * canvas.height * 4, 255);
  for (int i = 0; i < gif->ImageCount; ++i) {
    const SavedImage& s = gif->SavedImages[i];
    const ColorMapObject* map = s.ImageDesc.ColorMap ? s.ImageDesc.ColorMap : gif->SColorMap;
    for (int y = 0; y < s.ImageDesc.Height; ++y)
      for (int x = 0; x < s.ImageDesc.Width; ++x) {
        const GifColorType c = map->Colors[s.RasterBits[y * s.ImageDesc.Width + x]];
        const std::size_t at =
            4 * (static_cast<std::size_t>(y + s.ImageDesc.Top) * canvas.width + x + s.ImageDesc.Left);
        canvas.rgba[at] = c.Red, canvas.rgba[at + 1] = c.Green, canvas.rgba[at + 2] = c.Blue;
      }
    frames.push_back(canvas);
  }
  return frames;
}

class Gif : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.width = 480;
    options_.height = 360;
    scene_ = gait_scene_from_json(synthetic_trajectory());  // two half steps, 1.2 s
  }
  RenderOptions options_;
  GaitScene scene_;
};

TEST_F(Gif, DecodesWithTheExpectedFramesSizeDelaysAndLoop) {
  const std::vector<std::uint8_t> bytes = render_gif(synthetic_trajectory(), options_);
  ASSERT_GT(bytes.size(), 6u);
  EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + 6), "GIF89a");
  Reader reader;
  const GifPtr gif = slurp(bytes, reader);
  ASSERT_TRUE(gif);
  EXPECT_EQ(gif->SWidth, 480);
  EXPECT_EQ(gif->SHeight, 360);
  // 1.2 s at 0.04 s per frame, real time: 30 frames of 4/100 s
  ASSERT_EQ(gif->ImageCount, 30);
  int total = 0;
  for (int i = 0; i < gif->ImageCount; ++i) {
    GraphicsControlBlock gcb{};
    ASSERT_EQ(DGifSavedExtensionToGCB(gif.get(), i, &gcb), GIF_OK) << "frame " << i;
    EXPECT_GE(gcb.DelayTime, 2);  // browsers slow delays under 2 to 100 ms
    EXPECT_EQ(gcb.DelayTime, 4);
    total += gcb.DelayTime;
    // one fixed palette: the global one, no local colour tables
    EXPECT_EQ(gif->SavedImages[i].ImageDesc.ColorMap, nullptr);
  }
  EXPECT_EQ(total, 120);
  ASSERT_NE(gif->SColorMap, nullptr);
  EXPECT_EQ(gif->SColorMap->ColorCount, 256);

  // the NETSCAPE2.0 application extension, loop count 0 (forever), before the first frame
  bool loop = false;
  const SavedImage& first = gif->SavedImages[0];
  for (int e = 0; e + 1 < first.ExtensionBlockCount; ++e) {
    const ExtensionBlock& b = first.ExtensionBlocks[e];
    if (b.Function == APPLICATION_EXT_FUNC_CODE && b.ByteCount == 11 && std::memcmp(b.Bytes, "NETSCAPE2.0", 11) == 0) {
      const ExtensionBlock& sub = first.ExtensionBlocks[e + 1];
      ASSERT_EQ(sub.ByteCount, 3);
      EXPECT_EQ(sub.Bytes[0], 1);
      EXPECT_EQ(sub.Bytes[1] | (sub.Bytes[2] << 8), 0);
      loop = true;
    }
  }
  EXPECT_TRUE(loop);
}

TEST_F(Gif, FramesShowTheSamplesNearestTheirInstants) {
  const std::vector<GifFrame> plan = gif_frames(scene_, options_);
  ASSERT_EQ(plan.size(), 30u);
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const double t = scene_.samples.front().t + 0.04 * k;
    EXPECT_LE(std::abs(scene_.samples[plan[k].sample].t - t), 0.0025 + 1e-9) << "frame " << k;
  }
  const std::vector<std::uint8_t> bytes = render_gif(scene_, options_);
  Reader reader;
  const GifPtr gif = slurp(bytes, reader);
  ASSERT_TRUE(gif);
  const std::vector<Image> frames = composite(gif.get());
  ASSERT_EQ(frames.size(), plan.size());
  for (const std::size_t k : {std::size_t{0}, std::size_t{11}, std::size_t{13}, std::size_t{29}}) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const Image still = render_frame(scene_, plan[k].sample, options_);
    // the palette keeps the figure's colours exact and the edges close
    int exact_legs = 0, far = 0;
    for (int y = 0; y < still.height; ++y)
      for (int x = 0; x < still.width; ++x) {
        const auto p = still.at(x, y), q = frames[k].at(x, y);
        const int d = std::max({std::abs(p[0] - q[0]), std::abs(p[1] - q[1]), std::abs(p[2] - q[2])});
        far += d > 48;
        exact_legs += distance(p, style::kLegA) == 0 && d == 0;
      }
    EXPECT_LT(far, still.width * still.height / 500);
    EXPECT_GT(exact_legs, 300);
  }
}

TEST_F(Gif, FrameIntervalSetsTheFrameCountAndDelays) {
  options_.frame_interval = 0.1;
  std::vector<GifFrame> plan = gif_frames(scene_, options_);
  ASSERT_EQ(plan.size(), 12u);
  for (const GifFrame& f : plan) EXPECT_EQ(f.delay_cs, 10);
  // at the smallest interval every delay is still 2/100 s, summing to the duration
  options_.frame_interval = 0.02;
  plan = gif_frames(scene_, options_);
  ASSERT_EQ(plan.size(), 60u);
  int total = 0;
  for (const GifFrame& f : plan) {
    EXPECT_GE(f.delay_cs, 2);
    total += f.delay_cs;
  }
  EXPECT_EQ(total, 120);
  // an interval that does not divide the duration: delays of 3 and 4, still summing to 120
  options_.frame_interval = 0.035;
  plan = gif_frames(scene_, options_);
  total = 0;
  for (const GifFrame& f : plan) {
    EXPECT_GE(f.delay_cs, 3);
    EXPECT_LE(f.delay_cs, 4);
    total += f.delay_cs;
  }
  EXPECT_EQ(total, 120);
}

}  // namespace
}  // namespace gaitsynth::render
