//! The `jawcad` command-line tool: thin adapters over the jawcad libraries. Each subcommand parses
//! its flags into the library's options struct, calls one library function and writes the result
//! atomically (temporary file in the same folder, then rename), so a failed run leaves no output.

/// `writeln!` to stdout returning the I/O error (a closed pipe is not a panic).
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($t)*)?
    }};
}

/// `write!` to stdout returning the I/O error.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($t)*)?
    }};
}

mod cmd_biomech;
mod cmd_ct;
mod cmd_dental;
mod cmd_design_check;
mod cmd_fea;
mod cmd_mesh;
mod cmd_nurbs;
mod cmd_phantom;
mod cmd_plate;
mod cmd_render;
mod progress;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// jawcad: from patient data to a verified, manufacturable part.
#[derive(Parser)]
#[command(name = "jawcad", version, about, propagate_version = true)]
struct Cli {
    /// No progress bars (they are also hidden when stderr is not a terminal).
    #[arg(long, short = 'q', global = true)]
    quiet: bool,
    /// Worker threads (default: all cores). Results are identical for every thread count.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Mesh checks, repair, distance and surface operations.
    #[command(subcommand)]
    Mesh(cmd_mesh::MeshCommand),
    /// Procedural test subjects with known truth.
    #[command(subcommand)]
    Phantom(cmd_phantom::PhantomCommand),
    /// The plate paper's static bite-force model: tooth and condyle reactions, forces scaled to a bite.
    Biomech(cmd_biomech::BiomechArgs),
    /// The closed loop: design the plate, load it with the bite-force model, solve the FEA of bone,
    /// plate and screws, and give the verdict against the safety target.
    DesignCheck(Box<cmd_design_check::DesignCheckArgs>),
    /// Patient-specific plate design (the plate paper).
    #[command(subcommand)]
    Plate(cmd_plate::PlateCommand),
    /// General linear elastic statics on your own surfaces: `fea run JOB.toml`, `fea mesh SURFACE`.
    #[command(subcommand)]
    Fea(cmd_fea::FeaCommand),
    /// Draw meshes offscreen to a PNG.
    Render(cmd_render::RenderArgs),
    /// CT → bone model (the mandible paper): `ct mandible SCAN -o mandible.stl`, and one subcommand per stage.
    #[command(subcommand)]
    Ct(cmd_ct::CtCommand),
    /// NURBS reconstruction (the mandible paper, part 2): `nurbs fit MESH --step out.step --iges out.igs`.
    #[command(subcommand)]
    Nurbs(cmd_nurbs::NurbsCommand),
    /// Virtual plaster models (the plaster paper): `dental occlude --upper U --lower L -o OUT`, scan
    /// merge and repair, Tweed and GNA bases, measurements.
    #[command(subcommand)]
    Dental(cmd_dental::DentalCommand),
    /// The main job on the built-in phantom: generate a mandible, design a 10-hole plate on it from the
    /// shipped case file, write the plate, its report and its gap map, and print the plate's check.
    Demo(cmd_phantom::DemoArgs),
}

/// What every command gets besides its own flags.
pub struct Ctx {
    /// Progress bars and timings off.
    pub quiet: bool,
    bar: progress::Bar,
}

impl Ctx {
    /// Runs one stage of a command with a spinner on a terminal and its wall time on stderr (not with
    /// `--quiet`). Timings go to stderr only, so stdout and every output file stay deterministic.
    pub fn stage<T>(&self, name: &str, f: impl FnOnce() -> T) -> T {
        use jawcad_core::Progress;
        self.bar.stage(name, 0);
        let t0 = std::time::Instant::now();
        let out = f();
        self.bar.finish();
        if !self.quiet {
            eprintln!("{name}: {:.3} s", t0.elapsed().as_secs_f64());
        }
        out
    }
}

fn run(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global()?;
    }
    let ctx = Ctx { quiet: cli.quiet, bar: progress::Bar::new(cli.quiet) };
    match cli.command {
        Command::Mesh(c) => cmd_mesh::run(c, &ctx),
        Command::Phantom(c) => cmd_phantom::run(c, &ctx),
        Command::Biomech(a) => cmd_biomech::run(a, &ctx),
        Command::DesignCheck(a) => cmd_design_check::run(*a, &ctx),
        Command::Plate(c) => cmd_plate::run(c, &ctx),
        Command::Fea(c) => cmd_fea::run(c, &ctx),
        Command::Render(a) => cmd_render::run(a, &ctx),
        Command::Ct(c) => cmd_ct::run(c, &ctx),
        Command::Nurbs(c) => cmd_nurbs::run(c, &ctx),
        Command::Dental(c) => cmd_dental::run(c, &ctx),
        Command::Demo(a) => cmd_phantom::demo(a, &ctx),
    }
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        // `jawcad mesh check big.stl | head` closes the pipe early: not an error.
        if e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe) {
            return;
        }
        // One line: the library errors already name the file, the place and the problem.
        let msg = format!("{e:#}").replace('\n', " ");
        eprintln!("jawcad: error: {msg}");
        std::process::exit(1);
    }
}
