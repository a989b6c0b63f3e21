#include "app/render/Annotate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <stb/stb_easy_font.h>

namespace flowsculpt::render {

std::array<double, 3> mapColour(ColourMap map, double t) {
    t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0);
    auto mix = [](const double* a, const double* b, double s) {
        return std::array<double, 3>{a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s,
                                     a[2] + (b[2] - a[2]) * s};
    };
    if (map == ColourMap::Viridis) {
        static const double c[5][3] = {{0.267, 0.005, 0.329},
                                       {0.229, 0.322, 0.546},
                                       {0.128, 0.567, 0.551},
                                       {0.369, 0.789, 0.383},
                                       {0.993, 0.906, 0.144}};
        const int seg = std::min(3, int(t * 4));
        return mix(c[seg], c[seg + 1], std::clamp(t * 4 - seg, 0.0, 1.0));
    }
    static const double cool[3] = {0.230, 0.299, 0.754}, mid[3] = {0.865, 0.865, 0.865},
                        warm[3] = {0.706, 0.016, 0.150};
    return t < 0.5 ? mix(cool, mid, t * 2) : mix(mid, warm, (t - 0.5) * 2);
}

namespace {

void blend(std::vector<std::uint8_t>& rgba, int width, int height, int x, int y,
           std::array<std::uint8_t, 4> c) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    std::uint8_t* p = &rgba[4 * (std::size_t(y) * std::size_t(width) + std::size_t(x))];
    const int a = c[3];
    for (int k = 0; k < 3; ++k)
        p[k] = std::uint8_t((c[std::size_t(k)] * a + p[k] * (255 - a)) / 255);
    p[3] = 255;
}

void fill(std::vector<std::uint8_t>& rgba, int width, int height, int x0, int y0, int x1, int y1,
          std::array<std::uint8_t, 4> c) {
    for (int y = std::max(0, y0); y < std::min(height, y1); ++y)
        for (int x = std::max(0, x0); x < std::min(width, x1); ++x)
            blend(rgba, width, height, x, y, c);
}

}  // namespace

int textWidth(const std::string& text, int scale) {
    return scale * stb_easy_font_width(const_cast<char*>(text.c_str()));
}

void drawText(std::vector<std::uint8_t>& rgba, int width, int height, int x, int y,
              const std::string& text, int scale, std::array<std::uint8_t, 4> colour) {
    // stb_easy_font emits axis-aligned quads (4 vertices of x, y, z, colour: 16 bytes each).
    std::vector<char> buffer(text.size() * 300 + 64);
    const int quads = stb_easy_font_print(0, 0, const_cast<char*>(text.c_str()), nullptr,
                                          buffer.data(), int(buffer.size()));
    for (int q = 0; q < quads; ++q) {
        const float* v = reinterpret_cast<const float*>(buffer.data() + q * 64);
        const float qx0 = std::min(v[0], v[8]), qx1 = std::max(v[0], v[8]);
        const float qy0 = std::min(v[1], v[9]), qy1 = std::max(v[1], v[9]);
        fill(rgba, width, height, x + int(std::lround(qx0 * scale)),
             y + int(std::lround(qy0 * scale)), x + int(std::lround(qx1 * scale)),
             y + int(std::lround(qy1 * scale)), colour);
    }
}

std::string formatValue(double v) {
    char buf[32];
    const double a = std::fabs(v);
    if (v == 0 || (a >= 0.01 && a < 1e4))
        std::snprintf(buf, sizeof buf, "%.3g", v);
    else
        std::snprintf(buf, sizeof buf, "%.2e", v);
    return buf;
}

void drawColourBars(std::vector<std::uint8_t>& rgba, int width, int height,
                    const std::vector<ColourBar>& bars) {
    if (rgba.size() != 4 * std::size_t(width) * std::size_t(height)) return;
    const int scale = std::max(1, height / 360);  // 7-pixel glyphs: 14 px at 720 rows
    const int pad = 6 * scale, barWidth = std::max(120, width / 5), barHeight = 10 * scale;
    const int line = 9 * scale;
    int y = pad;
    for (const ColourBar& bar : bars) {
        const std::string lo = formatValue(bar.min), hi = formatValue(bar.max);
        const int panelWidth = std::max(barWidth, textWidth(bar.title, scale)) + 2 * pad;
        const int panelHeight = line + barHeight + line + 3 * pad;
        fill(rgba, width, height, pad, y, pad + panelWidth, y + panelHeight, {20, 22, 28, 190});
        const int x0 = 2 * pad;
        drawText(rgba, width, height, x0, y + pad, bar.title, scale, {235, 235, 235, 255});
        const int by = y + pad + line + pad / 2;
        for (int i = 0; i < barWidth; ++i) {
            const auto c = mapColour(bar.map, (i + 0.5) / barWidth);
            fill(rgba, width, height, x0 + i, by, x0 + i + 1, by + barHeight,
                 {std::uint8_t(c[0] * 255), std::uint8_t(c[1] * 255), std::uint8_t(c[2] * 255),
                  255});
        }
        const int ty = by + barHeight + pad / 2;
        drawText(rgba, width, height, x0, ty, lo, scale, {235, 235, 235, 255});
        drawText(rgba, width, height, x0 + barWidth - textWidth(hi, scale), ty, hi, scale,
                 {235, 235, 235, 255});
        y += panelHeight + pad;
    }
}

}  // namespace flowsculpt::render
