// FlowSculpt — annotations drawn on RGBA8 images on the CPU: the colour maps the surface shader
// and the slice share, and colour bars with a title, units and range (the screenshots carry
// them, so a picture in a report says what its colours mean).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace flowsculpt::render {

enum class ColourMap { CoolWarm, Viridis };

/// The map's colour at t in [0, 1] (clamped), as the shaders have it (surface.frag).
std::array<double, 3> mapColour(ColourMap map, double t);

/// A colour bar: `title` above it (the field and its units), the range's ends below it.
struct ColourBar {
    std::string title;
    double min = 0, max = 1;
    ColourMap map = ColourMap::CoolWarm;
};

/// Draws `bars` on the image (rgba, top row first) in a column at its top-left corner, each
/// on a translucent dark panel, scaled with the image's height.
void drawColourBars(std::vector<std::uint8_t>& rgba, int width, int height,
                    const std::vector<ColourBar>& bars);

/// Text in stb_easy_font's 7-pixel font at integer `scale`, top-left at (x, y).
void drawText(std::vector<std::uint8_t>& rgba, int width, int height, int x, int y,
              const std::string& text, int scale, std::array<std::uint8_t, 4> colour);
/// The width in pixels drawText gives `text` at `scale`.
int textWidth(const std::string& text, int scale);

/// "1.23e+04" style for the bar's ends: three significant figures.
std::string formatValue(double v);

}  // namespace flowsculpt::render
