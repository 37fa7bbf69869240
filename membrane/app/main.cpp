// plexus-membrane: the membrane participant (docs/protocol.md).
//   plexus-membrane --connect ipc:///path/coupler.sock [--role membrane/0] [--curve-key FILE --server-key FILE.pub]
// STEP: computes the node forces F(X_n) of every cell (seed eq. 12) and sends X_n, F_n;
// VELOCITIES: moves the nodes, X_{n+1} = X_n + u dt (eq. 17); OUTPUT: cell surfaces and the
// per-cell metrics (the seed's cross-section area among them); CHECKPOINT: node positions.
// Restarted from a checkpoint, it restores the positions and continues the output series.
#include <CLI/CLI.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <iostream>

#include "plexus/coupler/validate.hpp"
#include "plexus/io/cell_output.hpp"
#include "plexus/io/checkpoint.hpp"
#include "plexus/io/csv.hpp"
#include "plexus/membrane/mobility.hpp"
#include "plexus/membrane/dynamics.hpp"
#include "plexus/membrane/measures.hpp"
#include "plexus/membrane/reference_mesh.hpp"
#include "plexus/membrane/scene.hpp"
#include "plexus/membrane/topology.hpp"
#include "plexus/membrane/tweezers.hpp"
#include "plexus/participant/command_line.hpp"
#include "plexus/participant/participant.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using namespace plexus::membrane;
using protocol::MessageType;

namespace {

struct Cell {
  Mesh mesh;  // current positions in mesh.vertices
  Membrane membrane;
  std::vector<std::int32_t> triangles;  // flat, for output
};

class MembraneParticipant {
 public:
  explicit MembraneParticipant(participant::Participant& link) : link_(link) {
    const ConfigDocument doc = load_config_string(link.config(), "WELCOME config");
    ConfigNode root(doc.root, "");
    MembraneScene scene = read_membrane_scene(root, link.scene_dir());
    const std::size_t attached = adopt_reference_meshes(scene);
    loads_ = scene.loads;
    if (scene.cells.size() > 1) cell_repulsion_ = scene.cell_repulsion;
    implicit_ = scene.implicit;
    if (auto output = doc.root["output"].as_table()) surfaces_ = (*output)["cells"].value_or(false);
    // The lattice spacing bounds the velocities accepted (docs/protocol.md 6.1): [domain] is sent
    // read-only to a membrane that has a fluid.
    if (root.has("domain")) lattice_dx_ = root.table("domain").quantity("dx", dim::length);
    std::size_t nodes = 0;
    for (auto& spec : scene.cells) {
      Cell c{spec.mesh, make_membrane(spec.mesh, build_topology(spec.mesh), scene.moduli), {}};
      for (const auto& t : c.mesh.triangles) c.triangles.insert(c.triangles.end(), t.begin(), t.end());
      nodes += static_cast<std::size_t>(c.mesh.vertex_count());
      cells_.push_back(std::move(c));
    }
    positions_.resize(3 * nodes);
    forces_.resize(3 * nodes);
    if (link.restart_directory()) restore(*link.restart_directory());
    std::cout << "membrane: " << cells_.size() << " cells, " << nodes << " nodes, parameters \""
              << scene.parameter_set << "\""
              << (attached ? ", meshes from the WELCOME's reference_meshes" : ", meshes built from the config") << "\n"
              << std::flush;
    link.accept({static_cast<std::int64_t>(nodes), 0.0,
                 link.role() + " ready: " + std::to_string(cells_.size()) + " cells, " + std::to_string(nodes) + " nodes"});
  }

  void serve() {
    for (;;) {
      const protocol::Message msg = link_.next();
      switch (msg.type()) {
        case MessageType::step:
          if (auto bad = refused_header(msg)) link_.refuse(*bad);
          else loads_ ? relax_under_load(msg) : send_forces(msg.header.step, msg.header.time, msg.header.dt);
          break;
        case MessageType::velocities: move(msg); break;
        case MessageType::output: output(msg); break;
        case MessageType::checkpoint: checkpoint(msg); break;
        case MessageType::bye:
          if (implicit_.step_response > 0)
            std::cout << "membrane: implicit update, " << implicit_iterations_ << " BiCGSTAB iterations in all, "
                      << implicit_unconverged_ << " cell steps not converged\n"
                      << std::flush;
          link_.finish();
          return;
        default: link_.refuse(msg, "STEP, VELOCITIES, OUTPUT, CHECKPOINT or BYE");
      }
    }
  }

 private:
  // The cells' reference meshes attached to WELCOME (docs/protocol.md 4.1.2): the node order on
  // the wire is the attachment's. Each must be the cell the config describes (same nodes and
  // triangles, every node within 1 nm), else ERROR bad_value naming the attachment. Without any
  // (a coupler of protocol 1.1, or one started without plexus run) the cells are built from the
  // config as before. Returns the number adopted.
  std::size_t adopt_reference_meshes(MembraneScene& scene) {
    constexpr double tolerance = 1e-9;  // m
    std::size_t found = 0;
    std::string missing;
    for (std::size_t i = 0; i < scene.cells.size(); ++i) {
      const std::string name = reference_mesh_name(i);
      std::ifstream in(link_.scene_dir() / name, std::ios::binary);
      if (!in) {
        if (missing.empty()) missing = name;
        continue;
      }
      ++found;
      const std::string text{std::istreambuf_iterator<char>(in), {}};
      Mesh mesh;
      std::string got;
      try {
        mesh = parse_reference_mesh(std::as_bytes(std::span<const char>(text.data(), text.size())), name);
        const std::string why = reference_mesh_mismatch(mesh, scene.cells[i].mesh, tolerance);
        if (!why.empty()) got = "the attachment " + name + " is not the cell the config describes: " + why;
      } catch (const Error& e) {
        got = e.what();
      }
      if (!got.empty()) refuse_attachment(got);
      scene.cells[i].mesh = std::move(mesh);
    }
    if (found > 0 && !missing.empty())
      refuse_attachment("the WELCOME attaches " + std::to_string(found) + " reference meshes for " +
                        std::to_string(scene.cells.size()) + " cells: no " + missing);
    return found;
  }

  [[noreturn]] void refuse_attachment(const std::string& got) {
    const protocol::ErrorReport r{link_.role(), transport::coupler_role, std::string(coupler::bad_value_fault),
                                  "WELCOME", "one reference mesh per cell, the cell of the config (docs/protocol.md 4.1.2)",
                                  got, link_.role() + " refused WELCOME from coupler (bad_value): " + got};
    link_.refuse(r);
    throw participant::Refused(r.reason, "send each cell's reference mesh as plexus run writes it "
                                         "(reference_meshes/cell_<i>.ply), or none");
  }

  // STEP n (or, with streamed steps, VELOCITIES n-1): F(X_n) of every cell, sent with X_n as one
  // array of all nodes.
  void send_forces(std::uint64_t step, double time, double dt) {
    // The arrays sent last step are borrowed by the transport until released.
    link_.wait_released();
    std::size_t offset = 0;
    cell_forces_.resize(cells_.size());
    for (std::size_t id = 0; id < cells_.size(); ++id) {
      Cell& c = cells_[id];
      cell_forces_[id].setZero(3, c.mesh.vertex_count());
      membrane_forces(c.membrane, c.mesh.vertices, cell_forces_[id]);
    }
    if (cell_repulsion_.strength > 0) {  // two cells or more (contact.hpp)
      std::vector<const Positions*> x;
      std::vector<Positions*> f;
      for (std::size_t id = 0; id < cells_.size(); ++id) {
        x.push_back(&cells_[id].mesh.vertices);
        f.push_back(&cell_forces_[id]);
      }
      add_cell_repulsion(cell_repulsion_, x, f);
    }
    for (std::size_t id = 0; id < cells_.size(); ++id) {
      const auto n = static_cast<Eigen::Index>(cells_[id].mesh.vertex_count());
      Eigen::Map<Positions>(positions_.data() + offset, 3, n) = cells_[id].mesh.vertices;
      Eigen::Map<Positions>(forces_.data() + offset, 3, n) = cell_forces_[id];
      offset += static_cast<std::size_t>(3 * n);
    }
    link_.send(protocol::make_positions_forces(step, time, dt, positions_, forces_));
  }

  // Membrane-only scenes, STEP n: relax every cell quasi-statically under the n-th tweezers
  // force, starting from the previous equilibrium (tweezers.hpp; Mills et al. 2004).
  void relax_under_load(const protocol::Message& msg) {
    if (msg.header.step >= loads_->forces.size())
      throw Error(link_.role() + ": STEP " + std::to_string(msg.header.step) + " but [loads] lists only " +
                      std::to_string(loads_->forces.size()) + " forces",
                  "set [time] steps to the number of forces");
    TweezersOptions options;
    options.end_fraction = loads_->end_fraction;
    points_.clear();
    for (auto& c : cells_) {
      auto p = stretch_cell(c.membrane, c.mesh.vertices, {loads_->forces[msg.header.step]}, options);
      if (!p.front().relaxation.converged)
        throw Error(link_.role() + ": no equilibrium at " + std::to_string(p.front().force * 1e12) + " pN (residual " +
                        std::to_string(p.front().relaxation.residual) + ")",
                    "refine the mesh or lower the force step between loads");
      points_.push_back(p.front());
    }
    link_.send(protocol::make_step_done(msg.header.step + 1, msg.header.time + msg.header.dt));
  }

  // VELOCITIES n: X_{n+1} = X_n + u dt (seed eq. 17), answered with STEP_DONE(n+1), or with
  // streamed steps by POSITIONS_FORCES(n+1) (docs/protocol.md 4.2.1).
  // A malformed VELOCITIES, or one with a number refused at entry, is answered with ERROR and not
  // used (docs/protocol.md 6, 6.1); the coupler then ends the run.
  void move(const protocol::Message& msg) {
    protocol::NodeData nodes;
    try {
      nodes = protocol::read_node_data(msg);
    } catch (const protocol::DecodeError& e) {
      return link_.refuse(e);
    }
    if (nodes.velocities.size() != positions_.size())
      return link_.refuse(coupler::length_error(msg, "velocities", positions_.size() / 3, nodes.velocities.size() / 3,
                                                link_.role(), "coupler"));
    if (auto bad = refused_header(msg)) return link_.refuse(*bad);
    // No node moves more than one lattice spacing in a step: the immersed boundary's kernel spans
    // 2-4 spacings, and a faster node is a diverged fluid or a corrupted message.
    const double bound = lattice_dx_ > 0 ? lattice_dx_ / msg.header.dt : std::numeric_limits<double>::infinity();
    if (auto bad = coupler::first_bad_value("velocities", nodes.velocities, 3, bound,
                                            "|u| <= one lattice spacing per step, dx/dt = " + coupler::number_text(bound) +
                                                " m/s"))
      return link_.refuse(coupler::value_error(*bad, msg, link_.role(), "coupler"));
    std::size_t offset = 0;
    for (auto& c : cells_) {
      const auto n = static_cast<Eigen::Index>(c.mesh.vertex_count());
      const Eigen::Map<const Positions> u(nodes.velocities.data() + offset, 3, n);
      if (implicit_.step_response > 0) {
        // The fluid's step response at X_n (mobility.hpp), c = beta dt / (rho dx^3).
        const double dx = implicit_.dx;
        if (!mobility_)
          mobility_.emplace(implicit_.kernel, dx,
                            implicit_.step_response * msg.header.dt / (implicit_.density * dx * dx * dx));
        mobility_->set_positions(c.mesh.vertices);
        ImplicitStep step;
        step.mobility = [this](const Positions& f, Positions& v) { mobility_->apply(f, v); };
        const auto r = advance_positions_implicit(c.membrane, c.mesh.vertices, u, msg.header.dt, step);
        implicit_iterations_ += r.iterations;
        if (!r.converged) ++implicit_unconverged_;
      } else {
        advance_positions(c.mesh.vertices, u, msg.header.dt);
      }
      offset += static_cast<std::size_t>(3 * n);
    }
    const double next_time = msg.header.time + msg.header.dt;
    if (link_.streamed_steps()) return send_forces(msg.header.step + 1, next_time, msg.header.dt);
    link_.send(protocol::make_step_done(msg.header.step + 1, next_time));
  }

  // STEP and VELOCITIES: t finite; dt finite, positive and normal (it multiplies u in X + u dt).
  std::optional<protocol::ErrorReport> refused_header(const protocol::Message& msg) const {
    auto bad = coupler::bad_time_step("dt", msg.header.dt);
    if (!bad) bad = coupler::bad_time("time", msg.header.time);
    if (bad) return coupler::value_error(*bad, msg, link_.role(), "coupler");
    return std::nullopt;
  }

  // OUTPUT: the per-cell metrics (CSV, always) and the surfaces (HDF5 + XDMF, if [output] cells).
  void output(const protocol::Message& msg) {
    const fs::path dir = protocol::read_directory(msg);
    std::vector<std::string> files;
    // A restarted run continues the series it left at the checkpoint (docs/output.md, "Restarting a run").
    if (csv_.empty())
      for (std::size_t id = 0; id < cells_.size(); ++id) {
        const fs::path path = io::cell_metrics_path(dir, static_cast<std::int64_t>(id));
        csv_.push_back(restart_ ? io::CsvWriter::resume(path, io::cell_metrics_columns(), restart_->time)
                                : io::CsvWriter(path, io::cell_metrics_columns()));
        // A(0) of cross_section_change: a restarted run keeps the first row's, the run's start.
        initial_section_.push_back(std::nan(""));
        if (restart_) {
          const io::CsvTable kept = io::read_csv(path);
          if (!kept.rows.empty()) initial_section_.back() = kept.rows.front()[kept.column("cross_section_area")];
        }
      }
    for (std::size_t id = 0; id < cells_.size(); ++id) {
      const Mesh& m = cells_[id].mesh;
      const Vec3 c = centroid(m);
      // The seed's metric: the section through the centre of gravity parallel to the flow, in the
      // plane of the microscope's frames and of the geometry's mask (x-y; flow along x, z the depth).
      const PlaneSection section = xy_section(m, c);
      if (std::isnan(initial_section_[id])) initial_section_[id] = section.area;
      const double change = initial_section_[id] > 0 ? section.area / initial_section_[id] - 1 : 0.0;
      const double row[] = {msg.header.time, c.x(), c.y(), c.z(), volume(m), area(m), section.area,
                            taylor_deformation(m, 1), change, section.long_axis_angle};
      csv_[id].append(row);
      files.push_back(io::cell_metrics_path(dir, static_cast<std::int64_t>(id)).string());
    }
    if (loads_ && !points_.empty()) {
      if (tweezers_csv_.empty())
        for (std::size_t id = 0; id < cells_.size(); ++id)
          tweezers_csv_.emplace_back(dir / ("tweezers_" + std::to_string(id) + ".csv"),
                                     std::vector<io::CsvColumn>{{"force", "N"}, {"axial_diameter", "m"},
                                                                {"transverse_diameter", "m"}, {"residual", "1"}});
      for (std::size_t id = 0; id < cells_.size(); ++id) {
        const TweezersPoint& p = points_[id];
        const double row[] = {p.force, p.axial_diameter, p.transverse_diameter, p.relaxation.residual};
        tweezers_csv_[id].append(row);
        files.push_back((dir / ("tweezers_" + std::to_string(id) + ".csv")).string());
      }
    }
    if (surfaces_) {
      if (!cell_writer_)
        cell_writer_.emplace(restart_ ? io::CellSeriesWriter::resume(dir, io::Precision::float64, restart_->step)
                                      : io::CellSeriesWriter(dir));
      std::vector<io::CellSurface> surfaces;
      std::vector<Positions> forces(cells_.size());
      for (std::size_t id = 0; id < cells_.size(); ++id) {
        Cell& c = cells_[id];
        forces[id].setZero(3, c.mesh.vertex_count());
        membrane_forces(c.membrane, c.mesh.vertices, forces[id]);
        io::CellSurface s;
        s.id = static_cast<std::int64_t>(id);
        s.positions = {c.mesh.vertices.data(), static_cast<std::size_t>(c.mesh.vertices.size())};
        s.triangles = c.triangles;
        s.node_fields.push_back(
            {"force", "N", 3, std::span<const double>(forces[id].data(), static_cast<std::size_t>(forces[id].size()))});
        surfaces.push_back(std::move(s));
      }
      files.push_back(cell_writer_->write(static_cast<std::int64_t>(msg.header.step), msg.header.time, surfaces).string());
    }
    link_.send(protocol::make_output_done(msg.header.step, files));
  }

  void checkpoint(const protocol::Message& msg) {
    const fs::path path = fs::path(protocol::read_directory(msg)) / (file_role() + ".h5");
    io::CheckpointWriter w(path);
    for (std::size_t id = 0; id < cells_.size(); ++id) {
      const auto& x = cells_[id].mesh.vertices;
      w.write("cell_" + std::to_string(id), std::span<const double>(x.data(), static_cast<std::size_t>(x.size())),
              {static_cast<std::size_t>(x.cols()), 3});
    }
    w.set_attribute("step", static_cast<std::int64_t>(msg.header.step));
    w.set_attribute("time", msg.header.time);
    w.commit();
    link_.send(protocol::make_checkpoint_done(msg.header.step, {path.filename().string()}));
  }

  void restore(const fs::path& dir) {
    io::CheckpointReader r(dir / (file_role() + ".h5"));
    for (std::size_t id = 0; id < cells_.size(); ++id) {
      auto& x = cells_[id].mesh.vertices;
      const auto v = r.read_float64("cell_" + std::to_string(id), {static_cast<std::size_t>(x.cols()), 3});
      if (auto bad = coupler::first_bad_value("cell_" + std::to_string(id), v))
        throw Error(link_.role() + ": " + (dir / (file_role() + ".h5")).string() + ": " + bad->where() +
                        " is not finite (the run had diverged, or the file was damaged)",
                    "restart from an earlier checkpoint");
      x = Eigen::Map<const Positions>(v.data(), 3, x.cols());
    }
    restart_ = Checkpoint{r.int64_attribute("step"), r.float64_attribute("time")};
  }

  std::string file_role() const {
    std::string r = link_.role();
    std::replace(r.begin(), r.end(), '/', '_');
    return r;
  }

  participant::Participant& link_;
  double lattice_dx_ = 0;  // [domain] dx [m]; 0 without a fluid (no bound on |u|)
  std::vector<Cell> cells_;
  std::vector<double> positions_, forces_;  // all nodes, sent borrowed in POSITIONS_FORCES
  std::vector<Positions> cell_forces_;  // F(X_n) per cell, the cell-cell repulsion included
  CellRepulsion cell_repulsion_;       // strength 0 with one cell
  MembraneScene::Implicit implicit_;   // step_response 0: explicit Euler
  std::optional<StepMobility> mobility_;
  long implicit_iterations_ = 0, implicit_unconverged_ = 0;
  bool surfaces_ = false;
  std::vector<io::CsvWriter> csv_;
  std::vector<double> initial_section_;  // A(0) of each cell [m^2]
  std::optional<io::CellSeriesWriter> cell_writer_;
  std::optional<TweezersLoads> loads_;        // membrane-only scenes: quasi-static loading
  std::vector<TweezersPoint> points_;         // the last equilibrium of each cell under load
  std::vector<io::CsvWriter> tweezers_csv_;
  struct Checkpoint {
    std::int64_t step;
    double time;  // s
  };
  std::optional<Checkpoint> restart_;  // the checkpoint restored from, when restarted
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"plexus-membrane: membrane participant of plexus"};
  std::string endpoint, role = "membrane/0";
  participant::Options options;
  participant::add_command_line(app, endpoint, options);
  options.capabilities.emplace_back(protocol::streamed_steps);
  app.add_option("--role", role, "routing id: membrane/<index>")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  return participant::run_main(role, endpoint, options, [](participant::Participant& link) {
    MembraneParticipant membrane(link);
    membrane.serve();
  });
}
