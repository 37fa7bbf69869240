#include <gtest/gtest.h>

#include "plexus/common/config.hpp"
#include "plexus/common/units.hpp"

using namespace plexus;

TEST(Units, ParsesPrefixedCompoundUnits) {
  EXPECT_DOUBLE_EQ(parse_quantity("60 um/s").si, 60e-6);
  EXPECT_EQ(parse_quantity("60 um/s").dim, dim::velocity);
  EXPECT_DOUBLE_EQ(parse_quantity("1.2 mPa*s").si, 1.2e-3);
  EXPECT_EQ(parse_quantity("1.2 mPa*s").dim, dim::dynamic_viscosity);
  EXPECT_DOUBLE_EQ(parse_quantity("1025 kg/m^3").si, 1025.0);
  EXPECT_EQ(parse_quantity("1025 kg/m^3").dim, dim::density);
  EXPECT_NEAR(parse_quantity("5.3 uN/m").si, 5.3e-6, 1e-20);
  EXPECT_NEAR(parse_quantity("0.75 pN/um").si, 0.75e-6, 1e-20);  // pN/um == uN/m
  EXPECT_EQ(parse_quantity("2e-19 J").dim, dim::energy);
  EXPECT_NEAR(parse_quantity("1 pN*um").si, 1e-18, 1e-32);
  EXPECT_DOUBLE_EQ(parse_quantity("3 \xC2\xB5m").si, 3e-6);  // µm
  EXPECT_DOUBLE_EQ(parse_quantity("2 1/s").si, 2.0);
  EXPECT_EQ(parse_quantity("2 1/s").dim, dim::rate);
  EXPECT_DOUBLE_EQ(parse_quantity("7 ms").si, 7e-3);
  EXPECT_DOUBLE_EQ(parse_quantity("7 mm").si, 7e-3);
  EXPECT_EQ(parse_quantity("0.3").dim, dim::none);
  EXPECT_NEAR(parse_quantity("90 deg").si, 1.5707963267948966, 1e-15);
  EXPECT_EQ(parse_quantity("90 deg").dim, dim::none);
}

TEST(Units, RefusesMalformedText) {
  EXPECT_THROW(parse_quantity("um/s"), Error);
  EXPECT_THROW(parse_quantity("60um/s"), Error);
  EXPECT_THROW(parse_quantity("60 furlongs"), Error);
  EXPECT_THROW(parse_quantity("60 m^x"), Error);
}

TEST(Units, LatticeConversionRoundTrips) {
  const double dx = 0.5e-6, dt = 1e-7, rho = 1025;
  LatticeUnits lu(dx, dt, rho);
  EXPECT_DOUBLE_EQ(lu.velocity(60e-6), 60e-6 * dt / dx);
  EXPECT_DOUBLE_EQ(lu.kinematic_viscosity(1.2e-3 / rho), 1.2e-3 / rho * dt / (dx * dx));
  // A force in lattice units is F dt^2 / (rho dx^4).
  EXPECT_NEAR(lu.force(1e-12), 1e-12 * dt * dt / (rho * dx * dx * dx * dx), 1e-18);
  for (Dimension d : {dim::pressure, dim::tension, dim::energy, dim::force_density})
    EXPECT_NEAR(lu.to_si(lu.to_lattice(3.7, d), d), 3.7, 1e-12);
  EXPECT_THROW(LatticeUnits(0, dt, rho), Error);
}

TEST(Config, RefusesUnknownKeysMissingAndWrongUnits) {
  auto doc = load_config_string("[fluid]\nviscosity = \"1.2 mPa*s\"\ndensity = \"1025 kg/m^3\"\nviscosty = 3\n");
  ConfigNode root(doc.root, "");
  ConfigNode fluid = root.table("fluid");
  EXPECT_DOUBLE_EQ(fluid.quantity("viscosity", dim::dynamic_viscosity), 1.2e-3);
  try {
    fluid.quantity("density", dim::velocity);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "fluid.density");
    EXPECT_NE(std::string(e.what()).find("wrong unit"), std::string::npos);
  }
  try {
    fluid.finish();
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "fluid.viscosty");
  }
  try {
    fluid.quantity("tau", dim::none);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "fluid.tau");
  }
}

TEST(Config, RefusesNumberWithoutUnitAndReportsSyntaxLine) {
  auto doc = load_config_string("[domain]\ndx = 0.5\n");
  ConfigNode domain = ConfigNode(doc.root, "").table("domain");
  EXPECT_THROW(domain.quantity("dx", dim::length), ConfigError);
  try {
    load_config_string("[domain\n", "bad.toml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.toml:1"), std::string::npos);
  }
}
