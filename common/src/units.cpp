#include "plexus/common/units.hpp"

#include <cctype>
#include <cmath>
#include <charconv>
#include <string>

#include "plexus/common/error.hpp"

namespace plexus {
namespace {

struct Unit {
  double factor;
  Dimension dim;
};

Dimension operator+(Dimension a, Dimension b) { return {a.m + b.m, a.kg + b.kg, a.s + b.s}; }
Dimension operator*(int k, Dimension a) { return {k * a.m, k * a.kg, k * a.s}; }

bool symbol(std::string_view s, Unit& u) {
  if (s == "m") u = {1.0, dim::length};
  else if (s == "g") u = {1e-3, {0, 1, 0}};
  else if (s == "s") u = {1.0, dim::time};
  else if (s == "N") u = {1.0, dim::force};
  else if (s == "Pa") u = {1.0, dim::pressure};
  else if (s == "J") u = {1.0, dim::energy};
  else if (s == "Hz") u = {1.0, dim::rate};
  else if (s == "rad") u = {1.0, dim::none};
  else if (s == "deg") u = {3.14159265358979323846 / 180.0, dim::none};
  else return false;
  return true;
}

bool prefix(std::string_view p, double& f) {
  if (p == "p") f = 1e-12;
  else if (p == "n") f = 1e-9;
  else if (p == "u" || p == "\xC2\xB5" || p == "\xCE\xBC") f = 1e-6;  // u, µ (micro sign), μ (mu)
  else if (p == "m") f = 1e-3;
  else if (p == "c") f = 1e-2;
  else if (p == "k") f = 1e3;
  else return false;
  return true;
}

[[noreturn]] void bad(std::string_view text, const std::string& why) {
  throw Error("cannot read the quantity '" + std::string(text) + "': " + why,
              "write a number, a space and a unit, e.g. \"60 um/s\", \"1.2 mPa*s\", \"5.3 uN/m\"");
}

// One factor like "um", "s^2", "1".
Unit factor(std::string_view tok, std::string_view text) {
  int power = 1;
  if (auto caret = tok.find('^'); caret != std::string_view::npos) {
    auto p = tok.substr(caret + 1);
    auto [ptr, ec] = std::from_chars(p.data(), p.data() + p.size(), power);
    if (ec != std::errc() || ptr != p.data() + p.size()) bad(text, "bad power '" + std::string(p) + "'");
    tok = tok.substr(0, caret);
  }
  Unit u{1.0, dim::none};
  if (tok == "1") {
  } else if (!symbol(tok, u)) {
    bool ok = false;
    for (std::size_t n : {std::size_t(1), std::size_t(2)}) {  // µ is two bytes in UTF-8
      double f;
      Unit s;
      if (tok.size() > n && prefix(tok.substr(0, n), f) && symbol(tok.substr(n), s)) {
        u = {f * s.factor, s.dim};
        ok = true;
        break;
      }
    }
    if (!ok) bad(text, "unknown unit '" + std::string(tok) + "'");
  }
  return {std::pow(u.factor, power), power * u.dim};
}

}  // namespace

std::string to_string(Dimension d) {
  std::string out;
  auto put = [&](const char* name, int e) {
    if (e == 0) return;
    if (!out.empty()) out += ' ';
    out += name;
    if (e != 1) out += "^" + std::to_string(e);
  };
  put("kg", d.kg);
  put("m", d.m);
  put("s", d.s);
  return out.empty() ? "1 (dimensionless)" : out;
}

std::string describe(Dimension d) {
  struct Named { Dimension d; const char* name; };
  static const Named names[] = {
      {dim::length, "a length (m, um)"},           {dim::time, "a time (s, ms)"},
      {dim::rate, "a rate (1/s)"},                 {dim::velocity, "a velocity (m/s, um/s)"},
      {dim::acceleration, "an acceleration (m/s^2)"}, {dim::density, "a density (kg/m^3)"},
      {dim::dynamic_viscosity, "a dynamic viscosity (Pa*s, mPa*s)"},
      {dim::kinematic_viscosity, "a kinematic viscosity (m^2/s)"},
      {dim::pressure, "a pressure (Pa)"},          {dim::force, "a force (N, pN)"},
      {dim::force_density, "a force density (N/m^3)"},
      {dim::tension, "a tension or membrane modulus (N/m, uN/m, pN/um)"},
      {dim::energy, "an energy (J, pN*um)"},       {dim::none, "a pure number"}};
  for (const auto& n : names)
    if (n.d == d) return n.name;
  return to_string(d);
}

Quantity parse_quantity(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  double value = 0;
  auto [ptr, ec] = std::from_chars(text.data() + i, text.data() + text.size(), value);
  if (ec != std::errc()) bad(text, "it does not start with a number");
  if (!std::isfinite(value)) bad(text, "the number is not finite");
  std::string_view rest(ptr, text.data() + text.size() - ptr);
  while (!rest.empty() && std::isspace(static_cast<unsigned char>(rest.front()))) rest.remove_prefix(1);
  while (!rest.empty() && std::isspace(static_cast<unsigned char>(rest.back()))) rest.remove_suffix(1);

  Quantity q{value, dim::none};
  if (rest.empty()) return q;
  if (ptr == text.data() + i || !std::isspace(static_cast<unsigned char>(*ptr)))
    bad(text, "put a space between the number and the unit");
  int sign = 1;
  std::size_t start = 0;
  for (std::size_t k = 0; k <= rest.size(); ++k) {
    if (k == rest.size() || rest[k] == '*' || rest[k] == '/' || rest[k] == ' ') {
      auto tok = rest.substr(start, k - start);
      if (tok.empty()) bad(text, "empty factor in the unit");
      Unit u = factor(tok, text);
      q.si *= sign > 0 ? u.factor : 1.0 / u.factor;
      q.dim = q.dim + sign * u.dim;
      if (k < rest.size()) sign = rest[k] == '/' ? -1 : 1;
      start = k + 1;
    }
  }
  return q;
}

LatticeUnits::LatticeUnits(double dx, double dt, double rho) : dx_(dx), dt_(dt), rho_(rho) {
  if (!(dx > 0) || !(dt > 0) || !(rho > 0))
    throw Error("lattice scale factors must be positive (dx = " + std::to_string(dx) +
                    " m, dt = " + std::to_string(dt) + " s, rho = " + std::to_string(rho) + " kg/m^3)",
                "give a positive domain.dx, fluid.density and fluid.tau");
}

double LatticeUnits::scale(Dimension d) const {
  return std::pow(rho_, d.kg) * std::pow(dx_, d.m + 3 * d.kg) * std::pow(dt_, d.s);
}

}  // namespace plexus
