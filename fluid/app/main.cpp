// plexus-fluid: the lattice Boltzmann participant (docs/protocol.md).
//   plexus-fluid --connect ipc:///path/coupler.sock [--curve-key FILE --server-key FILE.pub]
// Gets its part of the scene in WELCOME, then answers the coupler: POSITIONS_FORCES are spread
// onto the grid (seed eq. 15), STEP collides and streams (eqs. 1-2) and sends the velocities
// interpolated at the same positions (eq. 16), OUTPUT writes fields, CHECKPOINT the populations.
// Restarted from a checkpoint, it restores the populations and continues the field series.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>

#include "plexus/coupler/validate.hpp"
#include "plexus/fluid/contact.hpp"
#include "plexus/fluid/ibm.hpp"
#include "plexus/fluid/mask.hpp"
#include "plexus/fluid/scene.hpp"
#include "plexus/fluid/spin_up.hpp"
#include "plexus/io/checkpoint.hpp"
#include "plexus/io/csv.hpp"
#include "plexus/io/fluid_output.hpp"
#include "plexus/participant/command_line.hpp"
#include "plexus/participant/participant.hpp"
#include "team.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using protocol::MessageType;

namespace {

constexpr int stability_interval = 50;  // steps between two stability checks
// walls.csv: distances to the nearest wall are exact up to this many cells; farther ones read
// as at least this (the field is clamped there; docs/output.md).
constexpr double walls_reach = 16;

// Lagrangian points of one membrane participant, in lattice units, kept from the spread to
// the interpolation so both use the same positions (power-consistent exchange, DESIGN.md).
struct Points {
  std::vector<double> positions;
  std::vector<double> velocities;
  // With an exchange interval k > 1 (docs/protocol.md 4.2.2): the membrane forces held over the k
  // steps, and the nodes as the fluid moves them within the exchange.
  std::vector<double> forces, moved, step_velocities;
  std::vector<double> hold_forces;  // [contact] wall_gap: the direct forcing of a held cell, next spread
};

class FluidParticipant {
 public:
  FluidParticipant(participant::Participant& link, fluid::FluidTeam& team) : link_(link), team_(team) {
    const ConfigDocument doc = load_config_string(link.config(), "WELCOME config");
    ConfigNode root(doc.root, "");
    scene_ = fluid::read_fluid_scene(root, link.scene_dir());
    if (auto output = doc.root["output"].as_table()) {
      if (auto fields = (*output)["fluid"].as_array())
        for (const auto& f : *fields) fields_.push_back(f.value_or(std::string{}));
    }
    fluid::MaskSegmentation segmentation;
    geometry_ = fluid::build_geometry(scene_, &segmentation);
    if (scene_.shape == fluid::Shape::Mask) std::cout << segmentation.summary();
    // On several ranks no populations yet: each rank allocates and loads its own (FluidTeam::start).
    solver_ = fluid::make_solver(geometry_, scene_.params,
                                 team_.several() ? fluid::Storage::deferred : fluid::Storage::whole);
    // One distance field for the cell-wall repulsion and walls.csv (built at the first walls.csv
    // row when the repulsion is off), exact within walls_reach cells of a wall.
    if (scene_.wall_repulsion.strength > 0)
      wall_distance_ = fluid::WallDistance(geometry_, std::max(walls_reach, scene_.wall_repulsion.range + 1.0));
    if (scene_.wall_gap > 0) {
      read_cell_nodes(link.scene_dir());
      if (wall_distance_.empty()) wall_distance_ = fluid::WallDistance(geometry_, walls_reach);
    }
    const fluid::StartFrom from = link.restart_directory() ? restore(*link.restart_directory())
                                                           : start_from_spin_up(fs::path(link.run_directory()) / "spin_up.h5");
    // Several ranks: the others build the same solver; every rank loads its part of `from`.
    const fluid::Started started = team_.start(geometry_, scene_.params, scene_.kernel, *solver_, stability_interval, from);
    if (started.step) restart_step_ = started.step;
    if (from.flux)
      std::cout << "fluid: developed flow from spin_up.h5: the flux through every plane is within "
                << 100 * started.flux_uniformity << " % of the inlet's (worst at x = " << started.worst_plane << ")\n"
                << std::flush;
    if (team_.several()) std::cout << team_.summary();
    const auto r = fluid::report(scene_, &geometry_);
    std::cout << fluid::format_report(r) << std::flush;
    link.accept({0, scene_.units.dt(), "fluid ready: " + std::to_string(r.fluid_cells) + " fluid cells, tau " +
                                           std::to_string(r.tau) + ", Re " + std::to_string(r.reynolds) +
                                           ", Ma " + std::to_string(r.mach)});
  }

  void serve() {
    for (;;) {
      const protocol::Message msg = link_.next();
      switch (msg.type()) {
        case MessageType::positions_forces: spread(msg); break;
        case MessageType::step: step(msg); break;
        case MessageType::output: output(msg); break;
        case MessageType::checkpoint: checkpoint(msg); break;
        case MessageType::bye:
          std::cout << team_.output_summary();
          team_.finish();
          report_nodes_in_solid();
          link_.finish();
          return;
        default: link_.refuse(msg, "POSITIONS_FORCES, STEP, OUTPUT, CHECKPOINT or BYE");
      }
    }
  }

 private:
  // POSITIONS_FORCES: X [m] -> lattice coordinates, F [N] -> lattice forces, spread (eq. 15).
  // A malformed one, or one with a number refused at entry, is answered with ERROR and not used
  // (docs/protocol.md 6, 6.1); the coupler then ends the run.
  void spread(const protocol::Message& msg) {
    protocol::NodeData nodes;
    try {
      nodes = protocol::read_node_data(msg);
    } catch (const protocol::DecodeError& e) {
      return link_.refuse(e);
    }
    if (auto bad = refused_nodes(msg, nodes)) return link_.refuse(*bad);
    Points& p = points_[nodes.origin];
    const std::size_t n = nodes.positions.size();
    link_.wait_released();  // last step's p.velocities went out borrowed: released before reuse
    p.positions.resize(n);
    p.velocities.resize(n);
    std::vector<double> forces(n);
    const double dx = scene_.units.dx();
    for (std::size_t i = 0; i < n; ++i) {
      p.positions[i] = (nodes.positions[i] - geometry_.origin[i % 3]) / dx;
      forces[i] = scene_.units.force(nodes.forces[i]);
    }
    if (exchange_ > 1) p.forces = forces;
    track_nodes_in_solid(nodes.origin, p.positions, msg.header.step);
    spread_held(nodes.origin, p.positions, std::move(forces));
    if (nodes.then_step) step(msg);  // streamed steps: the last POSITIONS_FORCES of step n stands in for STEP
  }

  // The node count of each cell, in wire order, from the reference meshes the coupler attaches
  // (docs/protocol.md 4.1.2: "element vertex N" in the fixed PLY header).
  void read_cell_nodes(const fs::path& scene_dir) {
    for (std::size_t i = 0;; ++i) {
      const fs::path file = scene_dir / "reference_meshes" / ("cell_" + std::to_string(i) + ".ply");
      std::ifstream in(file);
      if (!in) break;
      std::string line;
      std::size_t n = 0;
      while (std::getline(in, line) && line != "end_header")
        if (line.rfind("element vertex ", 0) == 0) n = std::strtoul(line.c_str() + 15, nullptr, 10);
      if (n == 0) fail(file.string() + " has no 'element vertex N' line with N > 0", "let plexus run write the reference meshes");
      cell_nodes_.push_back(n);
      cell_nodes_total_ += n;
    }
    if (cell_nodes_.empty())
      fail("[contact] wall_gap is set but the WELCOME carried no reference meshes (reference_meshes/cell_<i>.ply): "
           "the fluid cannot tell the cells apart",
           "run with plexus run, whose coupler (protocol 1.3) attaches them, or remove wall_gap");
  }

  // [contact] wall_gap (contact.hpp, hold_off_walls): no cell comes closer to a wall than the gap.
  void hold_off_walls(const std::string& origin, std::span<const double> x, std::span<double> u) {
    if (!(scene_.wall_gap > 0)) return;
    if (cell_nodes_total_ != x.size() / 3)
      fail(origin + " sends " + std::to_string(x.size() / 3) + " nodes, but the reference meshes hold " +
               std::to_string(cell_nodes_total_) + ": [contact] wall_gap needs the nodes of each cell",
           "run with plexus run, whose coupler attaches each cell's mesh (docs/protocol.md 4.1.2), or remove wall_gap");
    Points& p = points_[origin];
    const std::vector<double> before(u.begin(), u.end());
    const bool held = fluid::hold_off_walls(wall_distance_, scene_.wall_gap, x, cell_nodes_, u) > 0;
    held_ += held;
    if (!held) return;
    // Direct forcing (Uhlmann, J. Comput. Phys. 209 (2005) 448): the fluid at the nodes is given the
    // held cell's change of velocity du at the next spread, f_i = du_i / g_i (the one-step response
    // g_i of a field smooth over the cell, contact.hpp gram_row_sums), so that the fluid inside a
    // held cell stops with it: without it the fluid flows on through the held membrane
    // (docs/validation.md, "Contact of a stiff cell").
    const std::vector<double> g = fluid::gram_row_sums(scene_.kernel, x, cell_nodes_);
    p.hold_forces.assign(u.size(), 0.0);
    for (std::size_t i = 0; i < u.size(); ++i)
      if (g[i / 3] > 0) p.hold_forces[i] = (u[i] - before[i]) / g[i / 3];
  }

  // Spreads membrane forces (lattice units) at x with the cell-wall repulsion there (eq. 15).
  void spread_held(const std::string& origin, std::span<const double> x, std::vector<double> forces) {
    fluid::add_wall_forces(wall_distance_, scene_.wall_repulsion, x, forces);
    if (auto& h = points_[origin].hold_forces; h.size() == forces.size()) {
      for (std::size_t i = 0; i < h.size(); ++i) forces[i] += h[i];
      h.clear();
    }
    if (team_.spread(scene_.kernel, x, forces, *solver_) > 0)
      fail("a membrane node of " + origin + " left the fluid (its whole IBM stencil is solid or outside)",
           "place the cells further from walls and pillars, or refine domain.dx");
  }

  // docs/protocol.md 6.1: the header's time finite; positions finite and no farther from the domain
  // than its own size (a lattice index computed from a position beyond that would be absurd or
  // overflow); forces finite.
  std::optional<protocol::ErrorReport> refused_nodes(const protocol::Message& msg, const protocol::NodeData& nodes) {
    const std::string sender = "coupler";
    auto refuse = [&](const coupler::BadValue& bad) {
      auto r = coupler::value_error(bad, msg, "fluid", sender);
      if (!nodes.origin.empty()) r.reason += " (the nodes of " + nodes.origin + ")";
      return r;
    };
    if (auto bad = coupler::bad_time("time", msg.header.time)) return refuse(*bad);
    if (auto bad = coupler::first_bad_value("positions", nodes.positions)) return refuse(*bad);
    // A node force beyond 1000 lattice units (rho dx^4 / dt^2) would by itself drive its kernel's
    // cells far past Mach 1 within the step: no membrane sends one that the fluid could survive.
    const double force_bound = 1000 * scene_.units.scale(dim::force);
    if (auto bad = coupler::first_bad_value("forces", nodes.forces, 3, force_bound,
                                            "|F| <= 1000 lattice force units, " + coupler::number_text(force_bound) +
                                                " N (one alone would drive its cells past Mach 1 within the step)"))
      return refuse(*bad);
    const double n[3] = {double(geometry_.nx), double(geometry_.ny), double(geometry_.nz)};
    for (std::size_t i = 0; i < nodes.positions.size(); ++i) {
      const int a = static_cast<int>(i % 3);
      const double lo = geometry_.origin[a] - n[a] * geometry_.dx, hi = geometry_.origin[a] + 2 * n[a] * geometry_.dx;
      if (!(nodes.positions[i] >= lo && nodes.positions[i] <= hi))
        return refuse({"positions", i, 3, nodes.positions[i],
                       "within the domain extended by its own size, " + coupler::number_text(lo) + " to " +
                           coupler::number_text(hi) + " m"});
    }
    return std::nullopt;
  }

  // STEP (or POSITIONS_FORCES then_step): dt finite, positive and the fluid's own times the exchange
  // interval (it cannot step by another), t finite.
  std::optional<protocol::ErrorReport> refused_step(const protocol::Message& msg) {
    const double dt = coupling_dt();
    auto bad = coupler::bad_time_step("dt", msg.header.dt);
    if (!bad && std::abs(msg.header.dt - dt) > 1e-9 * dt)
      bad = coupler::BadValue{"dt", 0, 1, msg.header.dt,
                              "the fluid's dt = " + coupler::number_text(scene_.units.dt()) + " s (its CONFIG)" +
                                  (exchange_ > 1 ? " times the exchange interval " + std::to_string(exchange_) : "")};
    if (!bad) bad = coupler::bad_time("time", msg.header.time);
    if (bad) return coupler::value_error(*bad, msg, "fluid", "coupler");
    return std::nullopt;
  }

  // STEP (or the POSITIONS_FORCES marked then_step): collide and stream, then interpolate at the
  // spread positions (eq. 16) and answer. After then_step the last VELOCITIES ends the step
  // (docs/protocol.md 4.2.1); after STEP, STEP_DONE does. With an exchange interval k the membrane
  // forces are held for k steps while the fluid moves its copy of the nodes, X_{j+1} = X_j + u_j dt,
  // and spreads them there (HemoCell's separation of time scales: the material model is evaluated
  // every k steps, the nodes move every step); the answer is the mean of the k velocities, so the
  // membrane's X + k dt <u> lands where the fluid's copy did (docs/protocol.md 4.2.2).
  void step(const protocol::Message& msg) {
    if (auto bad = refused_step(msg)) return link_.refuse(*bad);
    if (pending_walls_) {  // every node of step n is spread: X_n of the output at step n
      write_walls_row(pending_walls_->dir, pending_walls_->time, false);
      pending_walls_.reset();
    }
    for (std::int64_t j = 0; j < exchange_; ++j) {
      team_.step(*solver_);  // on several ranks: then the cells read below are here
      // Checked before the velocities go out, so that a blow-up stops the step it happened in.
      if (solver_->steps_done() % stability_interval == 0)
        if (auto bad = team_.check_stability(*solver_)) {
          write_fields(fs::path(link_.run_directory()) / "instability", false, msg.header.step + 1,
                       msg.header.time + msg.header.dt);
          fail(bad->message(), bad->fix);
        }
      if (j == 0) {
        for (auto& [origin, p] : points_) {
          fluid::interpolate_velocities(scene_.kernel, p.positions, *solver_, p.velocities);
          hold_off_walls(origin, p.positions, p.velocities);
        }
        if (exchange_ == 1) break;
        for (auto& [origin, p] : points_) p.moved = p.positions;
      } else {
        for (auto& [origin, p] : points_) {
          p.step_velocities.resize(p.velocities.size());
          fluid::interpolate_velocities(scene_.kernel, p.moved, *solver_, p.step_velocities);
          hold_off_walls(origin, p.moved, p.step_velocities);
          for (std::size_t i = 0; i < p.velocities.size(); ++i) p.velocities[i] += p.step_velocities[i];
        }
      }
      if (j + 1 == exchange_) break;
      // The nodes move with this step's velocity (lattice units: dt = 1); the held forces go there.
      solver_->force_field().clear();
      for (auto& [origin, p] : points_) {
        const std::vector<double>& u = j == 0 ? p.velocities : p.step_velocities;
        for (std::size_t i = 0; i < p.moved.size(); ++i) p.moved[i] += u[i];
        spread_held(origin, p.moved, p.forces);
      }
    }
    const double to_si = scene_.units.dx() / scene_.units.dt() / static_cast<double>(exchange_);
    for (auto& [origin, p] : points_) {
      for (double& u : p.velocities) u *= to_si;
      link_.send(protocol::make_velocities(msg.header.step, msg.header.time, msg.header.dt, p.velocities, origin));
    }
    solver_->force_field().clear();
    if (msg.type() == MessageType::step)
      link_.send(protocol::make_step_done(msg.header.step + 1, msg.header.time + msg.header.dt));
  }

  io::UniformGrid grid() const {
    return {{std::size_t(geometry_.nx), std::size_t(geometry_.ny), std::size_t(geometry_.nz)}, geometry_.dx,
            geometry_.origin};
  }

  // The series of `dir`; a restarted run continues the one it left at the checkpoint.
  io::FluidSeriesWriter& series(const fs::path& dir, bool resumable) {
    auto it = writers_.find(dir.string());
    if (it != writers_.end()) return it->second;
    if (resumable && restart_step_)
      return writers_.emplace(dir.string(), io::FluidSeriesWriter::resume(dir, grid(), io::Precision::float64,
                                                                          *restart_step_))
          .first->second;
    return writers_.emplace(dir.string(), io::FluidSeriesWriter(dir, grid())).first->second;
  }

  // The fields the scene asks for into dir's series (resumable: the run's own, continued after a
  // restart). On several ranks each rank writes its band of planes (FluidTeam::write_fields).
  std::vector<std::string> write_fields(const fs::path& dir, bool resumable, std::uint64_t step, double time) {
    const auto want = [&](const char* f) { return std::find(fields_.begin(), fields_.end(), f) != fields_.end(); };
    fluid::FluidTeam::FieldOutput what{want("velocity"), want("pressure"), want("solid"),
                                       scene_.units.dx() / scene_.units.dt(), scene_.units.scale(dim::pressure),
                                       scene_.params.rho0};
    if (team_.several())
      return {team_.write_fields(dir.string(), resumable ? restart_step_ : std::nullopt,
                                 static_cast<std::int64_t>(step), time, what)};
    io::FluidSeriesWriter& writer = series(dir, resumable);
    std::vector<io::NodeField> fields;
    std::vector<double> velocity, pressure;
    if (what.velocity) {
      velocity = solver_->velocity_field();
      for (double& u : velocity) u *= what.velocity_scale;
      fields.push_back({"velocity", "m/s", 3, std::span<const double>(velocity)});
    }
    if (what.pressure) {
      pressure = solver_->density_field();
      for (std::size_t i = 0; i < pressure.size(); ++i)
        pressure[i] = fluid::output_pressure(geometry_.solid[i], pressure[i], what.rho0, what.pressure_scale);
      fields.push_back({"pressure", "Pa", 1, std::span<const double>(pressure)});
    }
    if (what.solid) fields.push_back({"solid", "1", 1, std::span<const std::uint8_t>(geometry_.solid)});
    return {writer.write(static_cast<std::int64_t>(step), time, fields).string()};
  }

  void output(const protocol::Message& msg) {
    const fs::path dir = protocol::read_directory(msg);
    auto files = write_fields(dir, true, msg.header.step, msg.header.time);
    // walls.csv needs X_n. After a step the fluid holds X_{n-1} and u(X_{n-1}), and X_n =
    // X_{n-1} + u dt (the membrane's update, docs/protocol.md 4.2); before the first step of a
    // run (t = 0, or a restart) it holds no nodes yet: the row waits for the first spread, X_n.
    if (!points_.empty()) write_walls_row(dir, msg.header.time, true);
    else pending_walls_ = PendingWalls{dir, msg.header.time};
    if (!walls_.empty() || pending_walls_) files.push_back((dir / "walls.csv").string());
    link_.send(protocol::make_output_done(msg.header.step, files));
  }

  // walls.csv, one row per output time: per membrane participant (origin), the smallest signed
  // distance of its nodes to a wall [m] (negative inside a solid) and how many of its nodes lie
  // in solid cells. The fluid sees the nodes of each membrane participant, not of each cell.
  void write_walls_row(const fs::path& dir, double time, bool advance) {
    if (walls_.empty()) {
      if (wall_distance_.empty()) wall_distance_ = fluid::WallDistance(geometry_, walls_reach);
      std::vector<io::CsvColumn> columns{{"time", "s"}};
      for (const auto& [origin, p] : points_) {
        std::string name = origin;
        std::replace(name.begin(), name.end(), '/', '_');
        columns.push_back({name + "_wall_distance", "m"});
        columns.push_back({name + "_nodes_in_solid", "1"});
      }
      const fs::path path = dir / "walls.csv";
      walls_.push_back(restart_step_ ? io::CsvWriter::resume(path, columns, double(*restart_step_) * coupling_dt())
                                     : io::CsvWriter(path, columns));
    }
    const double dx = scene_.units.dx(), step = coupling_dt() / dx;  // u [m/s] -> cells per coupling step
    std::vector<double> row{time}, x;
    for (const auto& [origin, p] : points_) {
      x = p.positions;
      if (advance)
        for (std::size_t i = 0; i < x.size(); ++i) x[i] += p.velocities[i] * step;
      double nearest = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i + 2 < x.size(); i += 3) nearest = std::min(nearest, wall_distance_.at(&x[i]));
      row.push_back(nearest * dx);
      row.push_back(static_cast<double>(fluid::points_in_solid(geometry_, x)));
    }
    walls_.front().append(row);
  }

  void checkpoint(const protocol::Message& msg) {
    const fs::path dir = protocol::read_directory(msg);
    if (team_.several()) {  // a file of each rank's cells, all in the manifest (docs/fluid.md)
      std::vector<std::string> files = team_.checkpoint(dir.string(), static_cast<std::int64_t>(msg.header.step));
      if (owes_hold_forces()) {
        io::CheckpointWriter w(dir / hold_file);
        write_hold_forces(w);
        w.commit();
        files.push_back(hold_file);
      }
      return link_.send(protocol::make_checkpoint_done(msg.header.step, files));
    }
    const fs::path path = dir / "fluid.h5";
    io::CheckpointWriter w(path);
    const auto f = solver_->populations();
    w.write("populations", f, {f.size()});
    write_hold_forces(w);
    w.set_attribute("steps_done", static_cast<std::int64_t>(solver_->steps_done()));
    w.set_attribute("step", static_cast<std::int64_t>(msg.header.step));
    w.commit();
    link_.send(protocol::make_checkpoint_done(msg.header.step, {path.filename().string()}));
  }

  // A run whose directory holds spin_up.h5 (plexus spin-up, fluid/spin_up.hpp) starts from that
  // developed flow at t = 0; without it the fluid starts at rest. The attributes are checked here,
  // the populations read by every rank for its own bricks (FluidTeam::start).
  fluid::StartFrom start_from_spin_up(const fs::path& path) {
    if (!fs::exists(path)) {
      if (geometry_.face(fluid::Face::XMin).kind == fluid::BoundaryKind::VelocityInlet)
        std::cout << "fluid: no spin_up.h5 in the run directory: the flow starts from rest "
                     "(plexus spin-up SCENE --out RUN develops it first)\n";
      return {};
    }
    io::CheckpointReader r(path);
    if (r.int64_attribute("cells") != static_cast<std::int64_t>(geometry_.cell_count()) ||
        r.int64_attribute("fluid_cells") != static_cast<std::int64_t>(geometry_.fluid_count()) ||
        r.float64_attribute("tau") != scene_.params.tau)
      fail(path.string() + " was spun up for another geometry or tau",
           "delete it and run plexus spin-up (or plexus run, which does it) again");
    return {fluid::StartFrom::whole_file, fs::absolute(path), true};
  }

  // A checkpoint of one process (fluid.h5, its populations read by every rank for its own bricks)
  // or of several (the rank files: FluidTeam::start, load_start); the direct forcing owed by a
  // held cell and the coupling step are rank 0's.
  fluid::StartFrom restore(const fs::path& dir) {
    if (!fs::exists(dir / "fluid.h5") && fs::exists(dir / fluid::FluidTeam::checkpoint_file(0))) {
      if (fs::exists(dir / hold_file)) read_hold_forces(io::CheckpointReader(dir / hold_file));
      return {fluid::StartFrom::rank_files, fs::absolute(dir), false};
    }
    io::CheckpointReader r(dir / "fluid.h5");
    restart_step_ = r.int64_attribute("step");
    read_hold_forces(r);
    return {fluid::StartFrom::whole_file, fs::absolute(dir / "fluid.h5"), false};
  }

  // The direct forcing a held cell still owes the fluid at a checkpoint ([contact] wall_gap): in
  // fluid.h5, or beside the rank files in fluid_hold.h5, so that a restart is bit for bit the
  // uninterrupted run. One membrane role: the coupler plans membrane/0 alone.
  static constexpr const char* hold_file = "fluid_hold.h5";
  bool owes_hold_forces() const {
    for (const auto& [origin, p] : points_)
      if (!p.hold_forces.empty()) return true;
    return false;
  }
  void write_hold_forces(io::CheckpointWriter& w) const {
    for (const auto& [origin, p] : points_)
      if (!p.hold_forces.empty()) w.write(hold_forces_name(origin), p.hold_forces, {p.hold_forces.size()});
  }
  void read_hold_forces(const io::CheckpointReader& r) {
    if (scene_.wall_gap > 0 && r.contains(hold_forces_name("membrane/0")))
      points_["membrane/0"].hold_forces = r.read_float64(hold_forces_name("membrane/0"), {3 * cell_nodes_total_});
  }

  // Membrane nodes whose nearest lattice cell is solid (contact.hpp), checked at every step: the
  // run log says when the first one appears and, at the end, the most there ever were.
  void track_nodes_in_solid(const std::string& origin, std::span<const double> positions, std::uint64_t step) {
    const std::size_t inside = fluid::points_in_solid(geometry_, positions);
    if (inside > 0 && most_in_solid_ == 0)
      std::cout << "fluid: warning: " << inside << " membrane node(s) of " << origin
                << " in solid cells at step " << step
                << " (contact.walls and contact.wall_strength keep them out; the cell may have been placed "
                   "overlapping a wall)\n"
                << std::flush;
    if (inside > most_in_solid_) {
      most_in_solid_ = inside;
      most_in_solid_step_ = step;
    }
  }
  void report_nodes_in_solid() const {
    if (points_.empty()) return;
    if (most_in_solid_ == 0)
      std::cout << "fluid: membrane nodes in solid cells: none at any step\n";
    else
      std::cout << "fluid: membrane nodes in solid cells: at most " << most_in_solid_ << " (step "
                << most_in_solid_step_ << ")\n";
    if (scene_.wall_gap > 0)
      std::cout << "fluid: cells held " << scene_.wall_gap << " dx off the walls (wall_gap) at " << held_
                << " interpolations\n";
    std::cout << std::flush;
  }

  static std::string hold_forces_name(std::string origin) {
    std::replace(origin.begin(), origin.end(), '/', '_');
    return "hold_forces_" + origin;
  }

  // The coupling step: the fluid's dt times the exchange interval granted in WELCOME.
  double coupling_dt() const { return scene_.units.dt() * static_cast<double>(exchange_); }

  // main() sends the ABORT naming this participant as the origin.
  [[noreturn]] void fail(const std::string& cause, const std::string& fix) { throw Error(cause, fix); }

  participant::Participant& link_;
  fluid::FluidTeam& team_;
  std::int64_t exchange_ = link_.exchange_interval();  // fluid steps per coupling step
  fluid::FluidScene scene_;
  fluid::Geometry geometry_;
  std::unique_ptr<fluid::FluidSolver> solver_;
  std::vector<std::string> fields_;
  std::map<std::string, Points> points_;
  std::map<std::string, io::FluidSeriesWriter> writers_;
  std::optional<std::int64_t> restart_step_;  // the checkpoint's step, when restarted
  fluid::WallDistance wall_distance_;         // cell-wall repulsion and walls.csv
  std::vector<std::size_t> cell_nodes_;       // nodes per cell, wire order ([contact] wall_gap)
  std::size_t cell_nodes_total_ = 0;
  std::uint64_t held_ = 0;                    // interpolations at which a cell was held (wall_gap), for the log
  std::vector<io::CsvWriter> walls_;          // walls.csv, once the nodes are known
  struct PendingWalls {
    fs::path dir;
    double time;
  };
  std::optional<PendingWalls> pending_walls_;  // an output before the first spread
  std::size_t most_in_solid_ = 0;
  std::uint64_t most_in_solid_step_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"plexus-fluid: lattice Boltzmann participant of plexus"};
  std::string endpoint;
  participant::Options options;
  participant::add_command_line(app, endpoint, options);
  options.capabilities.emplace_back(protocol::streamed_steps);
  options.capabilities.emplace_back(protocol::exchange_interval);
  bool overlap = false;
  app.add_flag("--overlap", overlap,
               "on several MPI ranks, overlap the halo exchange with the interior sweep (the same results; "
               "it costs 2-6 % on one machine, docs/fluid.md: try it across a network)");
  CLI11_PARSE(app, argc, argv);
  if (!fluid::FluidTeam::has_mpi() && fluid::FluidTeam::launcher_size() > 1) {
    std::cerr << "fluid: error: started as one of " << fluid::FluidTeam::launcher_size()
              << " MPI ranks, but this plexus-fluid was built without MPI\n"
                 "  fix: install openmpi-bin and libopenmpi-dev and rebuild (PLEXUS_MPI=ON), or run the fluid on 1 rank\n";
    return 1;
  }
  if (!fluid::FluidTeam::has_mpi() || !fluid::FluidTeam::launched_by_mpi()) {
    fluid::FluidTeam one;
    return participant::run_main("fluid", endpoint, options, [&](participant::Participant& link) {
      FluidParticipant fluid(link, one);
      fluid.serve();
    });
  }
  return fluid::run_ranks(argc, argv, [&](fluid::FluidTeam& team) {
    team.overlap_sweep(overlap);
    return participant::run_main("fluid", endpoint, options, [&](participant::Participant& link) {
      FluidParticipant fluid(link, team);
      fluid.serve();
    });
  });
}
