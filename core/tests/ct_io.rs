//! Reading CT data (TIFF stacks, raw volumes) and the errors bad input gives.

mod ct_common;

use ct_common::tempdir;
use fdem_core::ct::{
    process, read_raw, read_tiff_stack, write_raw, write_tiff_multipage, write_tiff_slices,
    CtOptions, GrainSelection, Median, Threshold, Volume, VoxelData,
};
use fdem_core::error::{Error, Location};

fn ramp<T: fdem_core::ct::Voxel>(dims: [usize; 3], scale: f64) -> Volume<T> {
    let n = dims[0] * dims[1] * dims[2];
    Volume::from_data(
        dims,
        [2e-6, 2e-6, 3e-6],
        (0..n)
            .map(|i| T::from_f64((i % 251) as f64 * scale))
            .collect(),
        "ramp",
    )
    .unwrap()
}

#[test]
fn tiff_folder_and_multipage_round_trip_8_and_16_bit() {
    let dir = tempdir();
    let v8: Volume<u8> = ramp([7, 5, 4], 1.0);
    let v16: Volume<u16> = ramp([7, 5, 4], 257.0);
    let paths = write_tiff_slices(&v8, &dir.path().join("a"), "s").unwrap();
    assert_eq!(paths.len(), 4);
    write_tiff_slices(&v16, &dir.path().join("b"), "s").unwrap();
    write_tiff_multipage(&v16, &dir.path().join("m.tif")).unwrap();
    let h = [2e-6, 2e-6, 3e-6];
    match read_tiff_stack(&dir.path().join("a"), h).unwrap() {
        VoxelData::U8(r) => {
            assert_eq!(r.dims, [7, 5, 4]);
            assert_eq!(r.data, v8.data);
            assert_eq!(r.voxel_size, h);
        }
        other => panic!("expected u8, got {}", other.type_name()),
    }
    for p in ["b", "m.tif"] {
        match read_tiff_stack(&dir.path().join(p), h).unwrap() {
            VoxelData::U16(r) => assert_eq!(r.data, v16.data),
            other => panic!("expected u16, got {}", other.type_name()),
        }
    }
}

#[test]
fn slices_sort_by_number_not_by_name() {
    // "s_10" sorts before "s_9" by name; by number it is last.
    let dir = tempdir();
    let d = dir.path();
    for z in [8usize, 9, 10] {
        let v = Volume::filled([3, 2, 1], [1e-6; 3], z as u8);
        let p = write_tiff_slices(&v, d, "tmp").unwrap();
        std::fs::rename(&p[0], d.join(format!("s_{z}.tif"))).unwrap();
    }
    let VoxelData::U8(v) = read_tiff_stack(d, [1e-6; 3]).unwrap() else {
        panic!()
    };
    assert_eq!(
        v.data.iter().step_by(6).copied().collect::<Vec<_>>(),
        vec![8, 9, 10]
    );
}

fn message(e: Error) -> String {
    e.to_string()
}

#[test]
fn missing_slice_names_both_neighbours() {
    let dir = tempdir();
    let v: Volume<u8> = ramp([4, 4, 5], 1.0);
    let paths = write_tiff_slices(&v, dir.path(), "scan").unwrap();
    std::fs::remove_file(&paths[2]).unwrap();
    let m = message(read_tiff_stack(dir.path(), [1e-6; 3]).unwrap_err());
    assert!(m.contains("missing slice 2"), "{m}");
    assert!(
        m.contains("scan_0001.tif") && m.contains("scan_0003.tif"),
        "{m}"
    );
}

#[test]
fn slices_of_other_size_or_depth_are_rejected_by_name() {
    let dir = tempdir();
    let v: Volume<u8> = ramp([4, 4, 3], 1.0);
    let paths = write_tiff_slices(&v, dir.path(), "scan").unwrap();
    // Slice 1 replaced by a 5 x 4 slice.
    let odd = write_tiff_slices(
        &Volume::filled([5, 4, 1], [1e-6; 3], 0u8),
        &dir.path().join("x"),
        "o",
    )
    .unwrap();
    std::fs::rename(&odd[0], &paths[1]).unwrap();
    let m = message(read_tiff_stack(dir.path(), [1e-6; 3]).unwrap_err());
    assert!(
        m.contains("scan_0001.tif") && m.contains("5 x 4") && m.contains("expected 4 x 4"),
        "{m}"
    );
    // Slice 1 replaced by a 16-bit slice of the right size.
    let odd = write_tiff_slices(
        &Volume::filled([4, 4, 1], [1e-6; 3], 0u16),
        &dir.path().join("y"),
        "o",
    )
    .unwrap();
    std::fs::rename(&odd[0], &paths[1]).unwrap();
    let m = message(read_tiff_stack(dir.path(), [1e-6; 3]).unwrap_err());
    assert!(
        m.contains("scan_0001.tif") && m.contains("16-bit") && m.contains("expected 8-bit"),
        "{m}"
    );
    // A file that is not a TIFF at all.
    std::fs::write(&paths[1], b"not a tiff").unwrap();
    let m = message(read_tiff_stack(dir.path(), [1e-6; 3]).unwrap_err());
    assert!(m.contains("scan_0001.tif"), "{m}");
}

#[test]
fn empty_folder_and_bad_voxel_size_are_errors() {
    let dir = tempdir();
    let m = message(read_tiff_stack(dir.path(), [1e-6; 3]).unwrap_err());
    assert!(m.contains("no TIFF slices"), "{m}");
    let v: Volume<u8> = ramp([2, 2, 2], 1.0);
    write_tiff_slices(&v, dir.path(), "s").unwrap();
    let m = message(read_tiff_stack(dir.path(), [1e-6, 0.0, 1e-6]).unwrap_err());
    assert!(m.contains("voxel size"), "{m}");
}

#[test]
fn raw_round_trip_and_big_endian() {
    let dir = tempdir();
    let v: Volume<u16> = ramp([6, 3, 2], 100.0);
    write_raw(&v, &dir.path().join("v.toml")).unwrap();
    let VoxelData::U16(r) = read_raw(&dir.path().join("v.toml"), [1e-6; 3]).unwrap() else {
        panic!()
    };
    assert_eq!(r.data, v.data);
    // A big-endian f32 file with a 3-byte preamble, written by hand.
    let vals = [1.5f32, -2.0, 3.25, 0.0];
    let mut bytes = vec![9u8, 9, 9];
    for x in vals {
        bytes.extend_from_slice(&x.to_be_bytes());
    }
    std::fs::write(dir.path().join("f.raw"), &bytes).unwrap();
    std::fs::write(
        dir.path().join("f.toml"),
        "file = \"f.raw\"\ndims = [2, 2, 1]\ntype = \"f32\"\nbyte_order = \"big\"\noffset = 3\n",
    )
    .unwrap();
    let VoxelData::F32(f) = read_raw(&dir.path().join("f.toml"), [1e-6; 3]).unwrap() else {
        panic!()
    };
    assert_eq!(f.data, vals);
}

#[test]
fn truncated_raw_and_bad_headers_are_reported() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("t.raw"), vec![0u8; 100]).unwrap();
    std::fs::write(
        d.join("t.toml"),
        "file = \"t.raw\"\ndims = [10, 10, 1]\ntype = \"u16\"\n",
    )
    .unwrap();
    match read_raw(&d.join("t.toml"), [1e-6; 3]).unwrap_err() {
        Error::Mesh {
            path,
            location,
            message,
        } => {
            assert!(path.ends_with("t.raw"));
            assert_eq!(location, Some(Location::Byte(100)));
            assert!(
                message.contains("truncated") && message.contains("expected 200"),
                "{message}"
            );
        }
        e => panic!("{e}"),
    }
    std::fs::write(
        d.join("b.toml"),
        "file = \"t.raw\"\ndims = [10, 10, 1]\ntype = \"i16\"\n",
    )
    .unwrap();
    match read_raw(&d.join("b.toml"), [1e-6; 3]).unwrap_err() {
        Error::Config { line, message, .. } => {
            assert_eq!(line, Some(3));
            assert!(message.contains("i16"), "{message}");
        }
        e => panic!("{e}"),
    }
    std::fs::write(
        d.join("c.toml"),
        "file = \"t.raw\"\ndims = [10, 10]\ntype = \"u8\"\n",
    )
    .unwrap();
    match read_raw(&d.join("c.toml"), [1e-6; 3]).unwrap_err() {
        Error::Config { line, .. } => assert_eq!(line, Some(2)),
        e => panic!("{e}"),
    }
    let m = message(read_raw(&d.join("missing.toml"), [1e-6; 3]).unwrap_err());
    assert!(m.contains("missing.toml"), "{m}");
}

/// A cube of grain grey 200 in a background of 40, in a 12^3 image.
fn cube_image(lo: usize, hi: usize) -> Volume<u8> {
    let mut v = Volume::filled([12; 3], [1e-5; 3], 40u8);
    v.source = "cube.tif".into();
    for z in lo..hi {
        for y in lo..hi {
            for x in lo..hi {
                let i = v.index(x, y, z);
                v.data[i] = 200;
            }
        }
    }
    v
}

#[test]
fn thresholds_selecting_nothing_or_everything_are_errors() {
    let v = cube_image(3, 8);
    for t in [250.0, 10.0] {
        let opts = CtOptions {
            threshold: Threshold::Value(t),
            ..CtOptions::default()
        };
        let m = message(process(&v, &opts).unwrap_err());
        assert!(
            m.contains("cube.tif") && m.contains(&format!("threshold {t}")),
            "{m}"
        );
        assert!(m.contains("40 to 200"), "{m}");
    }
    // A uniform image has no Otsu threshold.
    let flat = Volume::filled([4; 3], [1e-5; 3], 7u8);
    assert!(message(process(&flat, &CtOptions::default()).unwrap_err()).contains("Otsu"));
}

#[test]
fn grain_at_a_voxel_or_none_there() {
    let v = cube_image(3, 8);
    let at = |p| CtOptions {
        selection: GrainSelection::AtVoxel(p),
        median: Median::None, // a 3x3 median would round the cube's edges off
        ..CtOptions::default()
    };
    let s = process(&v, &at([5, 5, 5])).unwrap();
    assert_eq!(s.grains[0].voxels, 125);
    assert_eq!(s.grains[0].bbox_voxels, ([3; 3], [7; 3]));
    assert!((s.grains[0].voxel_volume() - 125e-15).abs() < 1e-24);
    let m = message(process(&v, &at([0, 0, 0])).unwrap_err());
    assert!(
        m.contains("no component at voxel [0, 0, 0]") && m.contains("cube.tif"),
        "{m}"
    );
    let m = message(process(&v, &at([12, 0, 0])).unwrap_err());
    assert!(m.contains("outside the image"), "{m}");
    let all = CtOptions {
        selection: GrainSelection::All { min_voxels: 1000 },
        median: Median::None,
        ..CtOptions::default()
    };
    let m = message(process(&v, &all).unwrap_err());
    assert!(m.contains("the largest has 125"), "{m}");
}

#[test]
fn multipage_with_a_page_of_other_size_names_the_page() {
    use tiff::encoder::{colortype, TiffEncoder};
    let dir = tempdir();
    let p = dir.path().join("m.tif");
    let mut bytes = std::io::Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut bytes).unwrap();
        enc.write_image::<colortype::Gray8>(4, 3, &[0u8; 12])
            .unwrap();
        enc.write_image::<colortype::Gray8>(4, 3, &[0u8; 12])
            .unwrap();
        enc.write_image::<colortype::Gray8>(3, 3, &[0u8; 9])
            .unwrap();
    }
    std::fs::write(&p, bytes.into_inner()).unwrap();
    let m = message(read_tiff_stack(&p, [1e-6; 3]).unwrap_err());
    assert!(
        m.contains("m.tif") && m.contains("page 2 is 3 x 3") && m.contains("expected 4 x 3"),
        "{m}"
    );
}

/// A 16-bit scan through a raw file: Otsu with one bin per grey level (65536 possible) and
/// the whole path; a ball of radius 14 voxels comes back within 2 % (binary voxelisation
/// error of a small ball, ~ 3 x 0.1 h / R).
#[test]
fn sixteen_bit_raw_scan_through_the_path() {
    let (n, h) = (36, 2e-5);
    let r = 14.0 * h;
    let c = [18.0 * h; 3];
    let (g, l) = fdem_core::ct::synthetic::ellipsoid(c, [r; 3], ct_common::rotation(0.0, 0.0));
    let mut v = fdem_core::ct::synthetic::phantom([n; 3], h, g, l, 4, 9000.0, 41000.0);
    fdem_core::ct::synthetic::add_gaussian_noise(&mut v, 800.0, 5);
    let v16: Volume<u16> = fdem_core::ct::synthetic::quantise(&v);
    let dir = tempdir();
    write_raw(&v16, &dir.path().join("scan.toml")).unwrap();
    let data = read_raw(&dir.path().join("scan.toml"), [h; 3]).unwrap();
    let scan = fdem_core::ct::process_data(&data, &CtOptions::default()).unwrap();
    // Otsu between the two levels, near their mean 25000 (noise is symmetric).
    assert!(
        (scan.threshold - 25000.0).abs() < 3000.0,
        "{}",
        scan.threshold
    );
    let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let e = scan.grains[0].voxel_volume() / exact - 1.0;
    assert!(e.abs() < 0.02, "{e}");
    assert!(matches!(scan.filtered, VoxelData::U16(_)));
}
