//! Shader checks that need no GPU: the kernel (the generated header and every file of
//! `shaders/`, joined) parses and validates with naga, every file is there and joined, the
//! structs shared with Rust have the same layout on both sides, and the constants the twins
//! share are the same bits.

use naga::valid::{Capabilities, ValidationFlags, Validator};
use preselect::geometry::Edge;
use preselect::sampling::Params;
use preselect::sampling::gpu::{
    BINDINGS, BindingKind, GpuCandidate, Job, ProbeOut, SAMPLES_PER_INVOCATION, SHADER,
    SHADER_FILES, WG_SIZE, shader_header,
};
use preselect::sampling::spatial::gpu::{SPATIAL_SHADER_FILES, spatial_header, spatial_shader};
use std::mem::{offset_of, size_of};

fn module() -> naga::Module {
    naga::front::wgsl::parse_str(&SHADER).expect("the kernel parses")
}

#[test]
fn the_kernel_parses_and_validates() {
    let module = naga::front::wgsl::parse_str(&SHADER)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&SHADER, "the kernel")));
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("the kernel: {}", e.emit_to_string(&SHADER)));
}

/// The kernel is the generated header and the files of `shaders/` as they are on disk,
/// every one of them, in order; a file left out of the join, or a stale build, fails here.
#[test]
fn every_shader_file_is_joined_into_the_kernel() {
    // The source tree's shaders/: CARGO_MANIFEST_DIR where cargo runs the test, else the
    // current directory (a prebuilt test binary run from the repository root, as
    // bench/device.sh does on a machine without the build tree).
    let dir = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| ".".into(), std::path::PathBuf::from)
        .join("shaders");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .expect("shaders/ exists")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "wgsl"))
        .map(|p| {
            p.file_name()
                .expect("a name")
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    on_disk.sort();
    let mut joined: Vec<String> = SHADER_FILES
        .iter()
        .chain(SPATIAL_SHADER_FILES)
        .map(|(f, _)| f.to_string())
        .collect();
    joined.sort();
    joined.dedup();
    assert_eq!(
        on_disk,
        joined,
        "the files of {} and those joined",
        dir.display()
    );
    let mut whole = shader_header();
    for (file, text) in SHADER_FILES {
        let disk = std::fs::read_to_string(dir.join(file)).expect("readable");
        assert_eq!(&disk, text, "{file}: the built-in text is the file on disk");
        assert!(text.contains("\nfn "), "{file}: defines no function");
        whole += text;
    }
    assert_eq!(whole, *SHADER);
    let mut spatial = spatial_header();
    for (file, text) in SPATIAL_SHADER_FILES {
        let disk = std::fs::read_to_string(dir.join(file)).expect("readable");
        assert_eq!(&disk, text, "{file}: the built-in text is the file on disk");
        spatial += text;
    }
    assert_eq!(spatial, spatial_shader());
}

fn wgsl_struct(m: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    for (_, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name)
            && let naga::TypeInner::Struct { members, span } = &ty.inner
        {
            let fields = members
                .iter()
                .map(|f| (f.name.clone().unwrap_or_default(), f.offset))
                .collect();
            return (fields, *span);
        }
    }
    panic!("struct {name} not in the kernel");
}

macro_rules! check_layout {
    ($m:expr, $wgsl:literal, $rust:ty, [$($field:ident),* $(,)?]) => {{
        let (fields, span) = wgsl_struct(&$m, $wgsl);
        let rust: Vec<(String, u32)> =
            vec![$((stringify!($field).to_string(), offset_of!($rust, $field) as u32)),*];
        assert_eq!(fields, rust, "{} field names and offsets", $wgsl);
        assert_eq!(span as usize, size_of::<$rust>(), "{} size", $wgsl);
    }};
}

#[test]
fn shared_structs_have_the_rust_layout() {
    let m = module();
    check_layout!(
        m,
        "Params",
        Params,
        [
            n_links,
            n_polygons,
            cols,
            rows,
            x_min,
            y_min,
            inv_tile,
            flags,
            w_sum,
            w_min,
            w_bend,
            f5_min_last,
            f5_max_prev,
            seed_lo,
            seed_hi,
            poly_edges,
            links,
            limits,
            above,
            edges,
        ]
    );
    check_layout!(m, "Edge", Edge, [a, b, d, inv_len2, _pad]);
    check_layout!(
        m,
        "Job",
        Job,
        [
            stream,
            boxes,
            first_lo,
            first_hi,
            source_first,
            offset,
            per_tile,
            count,
            iters,
            counts_base,
            cap,
            tag,
            col_lo,
            col_hi,
            row_lo,
            row_hi,
            survivors_at,
            _pad1,
            _pad2,
            _pad3,
        ]
    );
    check_layout!(
        m,
        "Candidate",
        GpuCandidate,
        [tile, fitness, index_lo, index_hi]
    );
    check_layout!(
        m,
        "ProbeOut",
        ProbeOut,
        [tile, verdict, fitness, _pad0, beta, px, py]
    );
}

/// The value of a named `const` of the module.
fn constant(m: &naga::Module, name: &str) -> naga::Literal {
    for (_, c) in m.constants.iter() {
        if c.name.as_deref() == Some(name) {
            match m.global_expressions[c.init] {
                naga::Expression::Literal(l) => return l,
                ref e => panic!("{name} is not a literal: {e:?}"),
            }
        }
    }
    panic!("const {name} not in the kernel");
}

fn f32_const(m: &naga::Module, name: &str) -> f32 {
    match constant(m, name) {
        naga::Literal::F32(v) => v,
        l => panic!("{name}: {l:?}"),
    }
}

fn u32_const(m: &naga::Module, name: &str) -> u32 {
    match constant(m, name) {
        naga::Literal::U32(v) => v,
        l => panic!("{name}: {l:?}"),
    }
}

#[test]
fn shared_constants_are_the_same_bits() {
    use preselect::arm;
    use preselect::sampling::kernel::{self, Verdict};
    use preselect::sampling::stream;
    let m = module();
    for (name, rust) in [
        ("TWO_OVER_PI", arm::TWO_OVER_PI),
        ("PIO2_HI", arm::PIO2_HI),
        ("PIO2_MID", arm::PIO2_MID),
        ("PIO2_LO", arm::PIO2_LO),
        ("S1", arm::S1),
        ("S2", arm::S2),
        ("S3", arm::S3),
        ("C1", arm::C1),
        ("C2", arm::C2),
        ("C3", arm::C3),
        ("BIG", f32::MAX),
    ] {
        assert_eq!(f32_const(&m, name).to_bits(), rust.to_bits(), "{name}");
    }
    for (name, rust) in [
        ("THREEFRY_PARITY", stream::THREEFRY_PARITY),
        ("FLAG_F4", kernel::FLAG_F4),
        ("FLAG_F5", kernel::FLAG_F5),
        ("FLAG_F6", kernel::FLAG_F6),
        ("FEASIBLE", Verdict::Feasible as u32),
        ("AREA", Verdict::Area as u32),
        ("READJUST", Verdict::Readjust as u32),
        ("REFINE", Verdict::Refine as u32),
        ("APPROACH", Verdict::Approach as u32),
        ("OBSTACLE", Verdict::Obstacle as u32),
        ("SELF_CROSSING", Verdict::SelfCrossing as u32),
        ("MAX_LINKS", preselect::scenario::MAX_LINKS as u32),
        ("MAX_POLYGONS", kernel::MAX_POLYGONS as u32),
        ("MAX_VERTICES", preselect::scenario::MAX_VERTICES as u32),
        ("MAX_EDGES", kernel::MAX_EDGES as u32),
        ("WG_SIZE", WG_SIZE),
        ("MAX_MASK_WORDS", SAMPLES_PER_INVOCATION as u32 / 32),
    ] {
        assert_eq!(u32_const(&m, name), rust, "{name}");
    }
}

/// The shader writes Threefry's 20 rounds out: their rotations, in order, are the Rust's
/// table, and the key is injected after every fourth round.
#[test]
fn threefry_rounds_are_the_rust_table() {
    use preselect::sampling::stream::THREEFRY_ROT;
    let start = SHADER
        .find("fn threefry4x32_20(")
        .expect("threefry4x32_20 in the shader");
    let body = &SHADER[start..start + SHADER[start..].find("\n}").expect("its end")];
    let mut got = Vec::new();
    let mut injections = Vec::new();
    for line in body.lines() {
        let mut rest = line;
        while let Some(at) = rest.find("rotl(") {
            let args = &rest[at + 5..];
            let amount = args.split(", ").nth(1).expect("rotl(word, amount)");
            let amount = amount.split("u)").next().expect("a u32 literal");
            got.push(amount.parse::<u32>().expect("a number"));
            rest = &args[1..];
        }
        if line.trim_start().starts_with("x0 += k") {
            injections.push(got.len());
        }
    }
    let want: Vec<u32> = (0..20).flat_map(|r| THREEFRY_ROT[r % 8]).collect();
    assert_eq!(got, want);
    assert_eq!(injections, vec![8, 16, 24, 32, 40]);
}

/// The blocks of the stream and the calls of F1 are written out for up to 16 links: a
/// larger MAX_LINKS in the Rust makes the kernel fail to build, not draw too few angles.
#[test]
fn unrolled_code_refuses_more_links_than_it_covers() {
    let header = shader_header();
    let line = format!(
        "const MAX_LINKS: u32 = {}u;",
        preselect::scenario::MAX_LINKS
    );
    assert!(header.contains(&line), "{header}");
    let more = SHADER.replace(&line, "const MAX_LINKS: u32 = 20u;");
    let e = naga::front::wgsl::parse_str(&more).expect_err("MAX_LINKS = 20 refused");
    let why = e.emit_to_string(&more);
    assert!(why.contains("const_assert"), "{why}");
}

/// The host's binding table ([`BINDINGS`], which builds the layout and the bind groups) is
/// the shader's: every `@group(0)` binding naga reflects has the table's index for its name
/// and the table's kind (uniform, or storage read-only or read-write), and nothing else is
/// bound. A swapped index or a binding made read-write in one place only fails here,
/// without a GPU.
#[test]
fn the_binding_table_is_the_shaders() {
    use naga::{AddressSpace, StorageAccess};
    let module = module();
    let mut reflected: Vec<(u32, String, &str)> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| {
            let b = g.binding.as_ref()?;
            assert_eq!(b.group, 0, "{:?}", g.name);
            let kind = match g.space {
                AddressSpace::Uniform => "uniform",
                AddressSpace::Storage { access } if access.contains(StorageAccess::STORE) => {
                    "read-write"
                }
                AddressSpace::Storage { .. } => "read-only",
                other => panic!("{:?}: {other:?}", g.name),
            };
            Some((b.binding, g.name.clone().expect("a named binding"), kind))
        })
        .collect();
    reflected.sort();
    let mut table: Vec<(u32, String, &str)> = BINDINGS
        .iter()
        .map(|b| {
            let kind = match b.kind {
                BindingKind::Uniform | BindingKind::DynamicUniform => "uniform",
                BindingKind::ReadOnly => "read-only",
                BindingKind::ReadWrite => "read-write",
            };
            (b.index, b.name.to_string(), kind)
        })
        .collect();
    table.sort();
    assert_eq!(reflected, table);
}

#[test]
fn the_spatial_kernel_parses_and_validates_with_the_rust_layout() {
    let src = spatial_shader();
    let module = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&src, "the spatial kernel")));
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("the spatial kernel: {}", e.emit_to_string(&src)));
    use preselect::sampling::spatial::gpu::{SpatialJob, SpatialProbeOut};
    use preselect::sampling::spatial::kernel::SpatialParams;
    check_layout!(
        module,
        "SpatialParams",
        SpatialParams,
        [
            n_joints,
            n_boxes,
            n_spheres,
            n_capsules,
            dims,
            flags,
            origin,
            inv_voxel,
            floor,
            approach_cos,
            clearance_cap,
            w_sum,
            w_min,
            w_bend,
            seed_lo,
            seed_hi,
            approach_axis,
            tool,
            allowed,
            radii,
            halves,
            limits,
            bend,
            origins,
            tip,
            boxes,
            spheres,
            capsules,
        ]
    );
    check_layout!(
        module,
        "SpatialJob",
        SpatialJob,
        [first_lo, first_hi, stream, count]
    );
    check_layout!(
        module,
        "SpatialProbeOut",
        SpatialProbeOut,
        [verdict, voxel, fitness, pad, q, end]
    );
}
