// Angle units: the one place degrees become radians and back.
#pragma once

#include <numbers>

namespace hair {

constexpr double DegToRad(double deg) { return deg * (std::numbers::pi / 180.0); }
constexpr double RadToDeg(double rad) { return rad * (180.0 / std::numbers::pi); }

}  // namespace hair
