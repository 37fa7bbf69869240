// The lattice Boltzmann solver (owned by the LBM work; extend, but keep these members:
// the immersed boundary, the fluid process and the output code are written against them).
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "plexus/fluid/force_field.hpp"
#include "plexus/fluid/geometry.hpp"
#include "plexus/fluid/partition.hpp"

namespace plexus::fluid {

enum class LatticeKind { D3Q19, D3Q27 };
enum class Collision { BGK, TRT };

struct FluidParams {
  LatticeKind lattice = LatticeKind::D3Q27;
  Collision collision = Collision::BGK;
  double tau = 1.0;                               // relaxation time; nu = (tau - 1/2) / 3
  double magic = 3.0 / 16.0;                      // TRT magic parameter Lambda
  std::array<double, 3> body_force{0, 0, 0};      // uniform force density, lattice units
  double rho0 = 1.0;                              // initial density
  double mach_limit = 0.1;                        // |u| / c_s allowed
  int brick_axis = -1;  // storage bricks along x, y, z (0, 1, 2); -1: the axis storing fewest cells
};

// What check_stability() found: the first sign that the run is blowing up.
struct Instability {
  std::int64_t step = 0;          // steps_done() when detected
  std::array<int, 3> cell{0, 0, 0};  // lattice coordinates of the worst cell
  double value = 0;               // the offending local Mach number |u|/c_s (NaN if not finite)
  std::string cause;              // "NaN density" or "local Mach number 0.23 > limit 0.1"
  std::string fix;                // what to change in the scene
  std::string message() const;    // one line naming step, cell, value and fix
};

// What the storage holds and what a step copies besides the sweep (benchmarks, docs/fluid.md).
struct StorageReport {
  int brick_axis = -1;
  std::size_t fluid_cells = 0;
  std::size_t fluid_bricks = 0, ghost_bricks = 0;  // stored slots: lanes x (fluid + ghost bricks)
  std::size_t fluid_lanes = 0;                     // lanes x fluid bricks: the cells a sweep computes
  std::size_t scalar_links = 0, moving_links = 0;  // copied after the sweep: periodic; with a delta
  std::size_t bounce_links = 0, wall_bricks = 0;   // bounce-back closed in the kernel, in so many bricks
  std::size_t outlet_cells = 0;
  std::size_t held_bricks = 0;       // bricks of populations this solver holds (all stored ones, or a rank's)
  std::size_t population_bytes = 0;  // the populations' array (populations().size() * 8)
  // Slots a direction of that array: the whole storage's, or a rank's held ones padded (docs/fluid.md,
  // "Layout of a rank's arrays").
  std::size_t population_stride = 0;
  std::size_t stored_populations = 0;  // the whole storage's populations (one process's populations().size())
  // The largest array of populations this solver ever allocated: the whole storage's if it was
  // built with Storage::whole, else its held bricks' (docs/fluid.md, "Start-up on several ranks").
  std::size_t peak_population_bytes = 0;
  // The same of the force field's arrays (ForceField::bytes, 25 B an index): the whole storage's
  // slots with Storage::whole, else only lanes x the held bricks (from distribute() on).
  std::size_t peak_force_field_bytes = 0;
  // A distributed solver: the fluid bricks it owns, and of them the ones whose sweep writes what
  // it sends after the even and the odd sweep (swept before HaloExchange::start()).
  std::size_t owned_bricks = 0;
  std::array<std::size_t, 2> boundary_bricks{0, 0};
};

// The worst fluid cell of check_stability(): the first non-finite one, else the largest Mach
// number, ties to the lower index; on several ranks the worst of the ranks' worst (FluidRanks).
struct WorstCell {
  double mach = 0;
  std::uint64_t index = UINT64_MAX;  // into fluid_slots()
  bool not_finite = false;
  static WorstCell worse(const WorstCell& a, const WorstCell& b) {
    if (a.not_finite != b.not_finite) return a.not_finite ? a : b;
    if (!a.not_finite && a.mach != b.mach) return a.mach > b.mach ? a : b;
    return a.index < b.index ? a : b;
  }
};

// Distributed memory (docs/fluid.md, "Running the fluid on several ranks"). Every rank builds the
// same solver (the same bricks, slots and cell ids as one process); distribute() then keeps only
// the populations of the bricks the rank holds (its fluid bricks and their ghost layer) and the
// rank sweeps the fluid bricks it owns. Plan indices are indices of the whole storage; a step
// is three phases (the sweep with the bounce-back links, the periodic links, the outlet), and
// between two phases some populations one rank wrote are read by another. The plan lists them.
// Phase p of a two-step cycle: 3 * (steps_done() % 2) + {0 sweep, 1 periodic links, 2 outlet}.
struct HaloPlan {
  static constexpr int phases = 6;
  int ranks = 1;
  // sends[phase][from * ranks + to]: the population indices `from` writes in that phase and `to`
  // reads before anyone writes them again, ascending. Empty for from == to.
  std::vector<std::vector<std::uint32_t>> sends[phases];
  const std::vector<std::uint32_t>& between(int phase, int from, int to) const {
    return sends[phase][static_cast<std::size_t>(from) * ranks + to];
  }
  std::size_t populations_per_step() const;  // all ranks, both steps of the cycle, halved
};

// Called by step() after each phase when the solver is distributed; moves the plan's
// populations of that phase between the ranks (an MPI implementation: fluid/mpi). start() sends
// what the rank wrote (it must have written all of it), finish() waits and writes what it
// receives; exchange() is both. A phase with no list on any rank does nothing.
// The sweep phase overlaps (docs/fluid.md, "Overlapping the exchange with the sweep"): the bricks
// writing a population of sent(phase) first, start(), the other bricks, finish(). The received
// populations are read only in a later phase, so the order changes no result.
class HaloExchange {
 public:
  virtual ~HaloExchange() = default;
  virtual void start(int phase, double* populations) = 0;
  virtual void finish(int phase, double* populations) = 0;
  void exchange(int phase, double* populations) {
    start(phase, populations);
    finish(phase, populations);
  }
  // Between start() and finish(), every `progress_every` bricks of the sweep (0: never), from the
  // master thread only: lets the messages move (an MPI library may move them only inside its calls).
  virtual void progress() {}
  // The populations (indices of the whole storage, ascending) this rank sends after `phase`.
  virtual std::vector<std::uint32_t> sent(int phase) const = 0;
  // Off by default: on this VM's shared memory and loopback TCP it costs 2-6 % (docs/fluid.md);
  // plexus-fluid --overlap turns it on, for networks where the messages move while the rank sweeps.
  bool overlap = false;
  std::size_t progress_every = 0;
};

class FluidSolver {
 public:
  virtual ~FluidSolver() = default;
  // One collide + stream + boundaries step, with Guo forcing from force_field() and the
  // uniform body force. Does not clear the force field (the caller does, after interpolation).
  virtual void step() = 0;
  virtual std::int64_t steps_done() const = 0;

  virtual const Geometry& geometry() const = 0;
  virtual const FluidParams& params() const = 0;
  virtual std::size_t fluid_cells() const = 0;
  // Dense map of the whole box (index x + nx (y + ny z)) to a fluid cell, -1 for solid. A cell is
  // the solver's storage slot: ids are not 0 .. fluid_cells() - 1. ForceField spans all slots on
  // one process, a rank's held bricks on a distributed solver (ForceField::index).
  virtual const std::int32_t* fluid_index() const = 0;
  virtual std::array<int, 3> coordinates(std::int32_t cell) const = 0;

  virtual ForceField& force_field() = 0;
  // Macroscopic moments of the current populations (eqs. 5-6 of the seed, Guo's half-force shift).
  virtual std::array<double, 3> velocity(std::int32_t cell) const = 0;
  virtual double density(std::int32_t cell) const = 0;
  // The moments of many cells at once: ux, uy, uz, rho of cells[k] at out[4 k] (the output on
  // several ranks); each cell as velocity() and density() give it.
  virtual void moments(std::span<const std::int32_t> cells, double* out) const;

  // Sets the populations of a fluid cell to the equilibrium of (rho, u) (initial conditions).
  virtual void set_equilibrium(std::int32_t cell, double rho, const std::array<double, 3>& u) = 0;

  // Changes the relaxation time to `tau` (and TRT's odd rate with it, Lambda kept) for the same
  // steady velocity field: at low Reynolds number that field does not depend on the viscosity and
  // the pressure scales with it, so each cell's density deviation from rho0 is scaled by
  // nu_new / nu_old and the non-equilibrium populations by their Chapman-Enskog dependence on the
  // rates (even part ~ tau+, odd part ~ tau- nu). Used by the spin-up (spin_up.hpp).
  virtual void change_relaxation(double tau) = 0;

  // Dense fields of the whole box for output, index x + nx (y + ny z), solid cells 0:
  // velocity 3 values per cell (ux, uy, uz), density 1 per cell.
  virtual std::vector<double> velocity_field() const = 0;
  virtual std::vector<double> density_field() const = 0;
  // Sum of all populations (lattice units): conserved with closed walls.
  virtual double total_mass() const = 0;
  // Flow rate through the plane x: sum of rho u_x / rho0 over its fluid cells (lattice
  // units). The mass flux over rho0, so that it is conserved along the flow exactly.
  virtual double flow_rate(int x) const = 0;

  // NaN or local |u|/c_s above FluidParams::mach_limit anywhere: the worst cell, else nothing.
  virtual std::optional<Instability> check_stability() const = 0;
  // The same in two halves, for several ranks: this solver's worst cell (on a distributed
  // solver: of the cells it owns), and what check_stability() reports for a worst cell.
  virtual WorstCell worst_cell() const;
  virtual std::optional<Instability> instability(const WorstCell& worst) const;

  // Checkpoints: the raw populations in storage order (their meaning depends on the parity
  // of steps_done()); restore() takes them back with the step count, bit-exactly.
  virtual std::span<const double> populations() const = 0;
  virtual StorageReport storage() const { return {}; }
  virtual void restore(std::span<const double> populations, std::int64_t steps_done) = 0;

  // Several ranks (see HaloPlan; a solver that cannot be distributed throws plexus::Error from
  // each of these). The fluid bricks, in storage order, with their fluid cells.
  virtual std::vector<BrickWeight> fluid_bricks() const;
  // The plan for `owner` (one rank per fluid brick, from decompose_bricks). It tracks the last
  // writer of every stored population (4 bytes each); the second form only the lists from and to
  // `rank` (the others empty, these the same), tracking the populations of its held bricks alone.
  virtual HaloPlan halo_plan(std::span<const int> owner, int ranks) const;
  virtual HaloPlan halo_plan(std::span<const int> owner, int ranks, int rank) const;
  // The bricks (storage numbers, ascending) each rank holds once distributed: the 27 bricks
  // around each of its fluid bricks (the sweep loads whole bricks of the rows it streams with)
  // and the brick of every population it reads or writes in any phase (the far side of a
  // periodic link along the brick axis). The ones it does not own are its ghost layer.
  virtual std::vector<std::vector<std::uint32_t>> held_bricks(std::span<const int> owner, int ranks) const;
  // From now on the solver holds only the populations of held_bricks(owner)[rank] (populations()
  // shrinks to them; a solver built with Storage::deferred allocates them here, at rest), step()
  // sweeps only the bricks with owner == rank (and their links and outlet cells) and calls
  // exchange->exchange() after each phase (the sweep: start() and finish() around the bricks that
  // write nothing it sends), with indices into the held populations (stored_index). The populations a rank does not own are stale outside the plan:
  // the moments of a cell are right on its owner only, elsewhere only after hold_velocity().
  virtual void distribute(std::span<const int> owner, int rank, HaloExchange* exchange);
  // The fluid brick (index into fluid_bricks()) holding a fluid cell.
  virtual std::size_t brick_of(std::int32_t cell) const;
  // The L::q population indices (of the whole storage) the next step reads for the fluid cell: its state.
  virtual void state_slots(std::int32_t cell, std::vector<std::uint32_t>& out) const;
  // An index of the whole storage (HaloPlan, state_slots) into populations(): itself until
  // distribute(), then into the held bricks (the population must be in one).
  virtual std::size_t stored_index(std::size_t whole) const;
  // A distributed solver's velocity() of a cell it does not own, as its owner computed it after
  // this step (FluidRanks::gather); forgotten at the next step.
  virtual void hold_velocity(std::int32_t cell, const std::array<double, 3>& u);
  // A restart from cell states (FluidTeam::checkpoint's rank files), piece by piece: restore_rest()
  // puts every held population at rest (rho0, u = 0) and sets the step count; restore_cells() then
  // takes the states (L::q values each, as state_slots() lists them) of `cells` (indices into
  // fluid_slots()) that this solver owns, skipping the others, and returns how many it took. The
  // populations no state holds stay at rest: no step reads them before writing them, and those a
  // rank holds for another rank's cells are read only after the plan sent them.
  virtual void restore_rest(std::int64_t steps_done);
  virtual std::size_t restore_cells(std::span<const std::int64_t> cells, std::span<const double> states);
  // The whole storage's populations (a one-process file: spin_up.h5, fluid.h5) without holding them
  // whole: read(first, out) fills `out` with the populations [first, first + out.size()) of the
  // whole storage; the solver asks for pieces of at most `piece` values covering its held bricks
  // and keeps theirs. With the step count, as restore().
  using ReadPopulations = std::function<void(std::size_t first, std::span<double> out)>;
  virtual void restore_pieces(std::int64_t steps_done, const ReadPopulations& read,
                              std::size_t piece = std::size_t(1) << 20);
  virtual std::span<double> mutable_populations();
  // The fluid cells' slots in storage order (as fluid_index() holds them).
  virtual std::span<const std::int32_t> fluid_slots() const;
};

// The solver's fluid bricks over `ranks` ranks: both curves of partition.hpp, the one whose halo
// plan moves fewer populations (ties: Curve::cells).
Decomposition decompose(const FluidSolver& solver, int ranks);

// Storage::whole: the populations of every stored brick, from construction (one process).
// Storage::deferred: none until distribute() allocates the held bricks' (one of several ranks:
// then no rank ever holds the whole lattice's populations); until then only the geometry, the
// brick tables and the queries for several ranks (fluid_bricks, halo_plan, held_bricks) work.
enum class Storage { whole, deferred };

// Builds the solver for a geometry, refusing (plexus::Error, with the fix) tau <= 1/2,
// wall or inlet velocities above the Mach limit and inconsistent boundaries.
// Populations start at equilibrium with rho0 and u = 0.
std::unique_ptr<FluidSolver> make_solver(const Geometry& geometry, const FluidParams& params,
                                         Storage storage = Storage::whole);

}  // namespace plexus::fluid
