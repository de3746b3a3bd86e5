use super::*;

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("l2d2-files-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_regular_file_is_replaced_and_no_temporary_stays() {
    let d = temp("regular");
    let f = d.join("a.txt");
    write_atomic(&f, b"one").unwrap();
    write_atomic(&f, b"two").unwrap();
    assert_eq!(std::fs::read(&f).unwrap(), b"two");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
}

#[cfg(unix)]
#[test]
fn a_symlink_stays_a_link_and_its_target_is_written() {
    let d = temp("link");
    let target = d.join("real.txt");
    std::fs::write(&target, b"old").unwrap();
    let link = d.join("link.txt");
    std::os::unix::fs::symlink("real.txt", &link).unwrap();
    write_atomic(&link, b"new").unwrap();
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read(&target).unwrap(), b"new");
    // A dangling link creates its target.
    let dangling = d.join("dangling.txt");
    std::os::unix::fs::symlink(d.join("made.txt"), &dangling).unwrap();
    write_atomic(&dangling, b"made").unwrap();
    assert_eq!(std::fs::read(d.join("made.txt")).unwrap(), b"made");
    assert!(std::fs::symlink_metadata(&dangling).unwrap().file_type().is_symlink());
}

#[cfg(target_os = "linux")]
#[test]
fn devices_are_written_straight_and_a_full_one_is_an_error() {
    use std::os::unix::fs::FileTypeExt;
    write_atomic(Path::new("/dev/null"), b"gone").unwrap();
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    let e = write_atomic(Path::new("/dev/full"), b"no room").unwrap_err();
    assert_eq!(e.raw_os_error(), Some(libc::ENOSPC), "{e}");
    assert!(std::fs::metadata("/dev/full").unwrap().file_type().is_char_device());
    assert_eq!(output_target(Path::new("-")).unwrap(), OutputTarget::Stdout);
    // /dev/stdout is a link through /proc to the process's own output, whatever that is.
    if let Ok(OutputTarget::File(f)) = output_target(Path::new("/dev/stdout")) {
        assert!(f.is_file(), "stdout resolved to {}, which is not the file it writes", f.display());
    }
}

#[test]
fn folders_and_files_in_the_way_are_named() {
    let d = temp("way");
    let e = write_atomic(&d, b"x").unwrap_err();
    assert!(e.to_string().contains("is a folder, not a file"), "{e}");
    let file = d.join("plain");
    std::fs::write(&file, b"x").unwrap();
    let e = write_atomic(&file.join("sub").join("out.png"), b"x").unwrap_err();
    assert_eq!(e.to_string(), format!("{} is a file, not a folder", file.display()));
    let e = OutputFolder::begin(&file).unwrap_err();
    assert!(e.to_string().contains("is a file, not a folder"), "{e}");
}

#[test]
fn stale_temporaries_of_dead_runs_are_swept_and_live_ones_kept() {
    let d = temp("sweep");
    // No process has an id this large (Linux caps ids at 2^22).
    let dead = d.join(".report.json.tmp-999999999-3");
    let live = d.join(format!(".report.md.tmp-{}-0", std::process::id()));
    let user = d.join(".hidden.tmp-notes");
    for f in [&dead, &live, &user] {
        std::fs::write(f, b"x").unwrap();
    }
    std::fs::create_dir(d.join(".out.staging-999999999-0")).unwrap();
    std::fs::write(d.join(".out.staging-999999999-0").join("report.json"), b"{}").unwrap();
    assert_eq!(sweep_stale_temporaries(&d), 2);
    assert!(!dead.exists() && live.exists() && user.exists());
    assert!(!d.join(".out.staging-999999999-0").exists());
}

#[test]
fn a_report_folder_is_replaced_as_a_whole_and_keeps_the_users_files() {
    let d = temp("set");
    let out = d.join("out");
    std::fs::create_dir_all(out.join("checkpoints")).unwrap();
    std::fs::write(out.join("report.json"), b"old").unwrap();
    std::fs::write(out.join("report.md"), b"old").unwrap();
    std::fs::write(out.join("checkpoints").join("p.bpk"), b"old").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();

    // A failed run leaves the old set as it was, and nothing beside it.
    {
        let set = OutputFolder::begin(&out).unwrap();
        write_atomic(&set.path().join("report.json"), b"half").unwrap();
    }
    assert_eq!(std::fs::read(out.join("report.json")).unwrap(), b"old");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);

    let set = OutputFolder::begin(&out).unwrap();
    write_atomic(&set.path().join("report.json"), b"new").unwrap();
    set.commit().unwrap();
    assert_eq!(std::fs::read(out.join("report.json")).unwrap(), b"new");
    assert!(!out.join("report.md").exists(), "an old run's file survived into the new set");
    assert!(!out.join("checkpoints").exists());
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);

    // A failed first run creates no folder.
    let fresh = d.join("fresh");
    drop(OutputFolder::begin(&fresh).unwrap());
    assert!(!fresh.exists());
}

#[test]
fn inputs_are_capped_and_a_byte_order_mark_is_dropped() {
    let d = temp("read");
    let f = d.join("bom.csv");
    std::fs::write(&f, "\u{feff}u,v\n").unwrap();
    assert_eq!(read_capped(&f, 100).unwrap(), "u,v\n");
    assert!(read_capped(&f, 3).unwrap_err().to_string().contains("larger than"));
    assert_eq!(read_capped(&d, 100).unwrap_err().to_string(), "is a folder, not a file");
    assert!(read_bytes_capped(&f, 3).unwrap_err().to_string().contains("larger than 3 bytes"));
    // Devices and pipes are refused by what they are: /dev/zero never ends and opening a FIFO
    // would wait for a writer forever.
    #[cfg(unix)]
    {
        for dev in ["/dev/zero", "/dev/null"] {
            let e = read_bytes_capped(Path::new(dev), 1 << 20).unwrap_err().to_string();
            assert!(e.contains("not a regular file"), "{dev}: {e}");
        }
        let fifo = d.join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        assert!(read_input(&fifo).unwrap_err().to_string().contains("not a regular file"));
        assert!(read_image(&fifo).unwrap_err().to_string().contains("not a regular file"));
    }
}

#[cfg(unix)]
#[test]
fn an_output_folder_behind_a_link_stays_a_link_and_sub_folders_keep_the_users_files() {
    let d = temp("set-link");
    let real = d.join("real");
    std::fs::create_dir_all(real.join("model")).unwrap();
    std::fs::write(real.join("model").join("mine.bin"), b"mine").unwrap();
    std::fs::write(real.join("model").join("model.onnx"), b"old").unwrap();
    let link = d.join("link");
    std::os::unix::fs::symlink(&real, &link).unwrap();

    let set = OutputFolder::begin(&link).unwrap();
    std::fs::create_dir(set.path().join("model")).unwrap();
    write_atomic(&set.path().join("model").join("model.onnx"), b"new").unwrap();
    set.commit().unwrap();
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    assert_eq!(std::fs::read(real.join("model").join("model.onnx")).unwrap(), b"new");
    assert_eq!(std::fs::read(real.join("model").join("mine.bin")).unwrap(), b"mine", "the user's file is kept");
    let mut names: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
    names.sort();
    assert_eq!(names, ["link", "real"], "nothing left beside them");

    let dangling = d.join("dangling");
    std::os::unix::fs::symlink(d.join("nowhere"), &dangling).unwrap();
    assert!(OutputFolder::begin(&dangling).unwrap_err().to_string().contains("leads to no folder"));
}

#[cfg(target_os = "linux")]
#[test]
fn an_output_folder_that_cannot_be_written_is_named() {
    // /proc refuses new entries even to root, so this holds in any container.
    let e = OutputFolder::begin(Path::new("/proc/l2d2-out")).unwrap_err();
    assert!(e.to_string().starts_with("cannot write /proc/l2d2-out: "), "{e}");
    let e = OutputFolder::begin(Path::new("/proc/l2d2-parent/out")).unwrap_err();
    assert!(e.to_string().contains("/proc/l2d2-parent"), "{e}");
}

#[test]
fn a_non_finite_json_number_is_explained() {
    let text = "{\n  \"a\": 1,\n  \"b\": NaN\n}";
    let e = serde_json::from_str::<serde_json::Value>(text).unwrap_err();
    let m = json_error(text, &e);
    assert!(m.contains("line 3 column 8") && m.contains("JSON has no NaN"), "{m}");
    let text = "{\"a\": -Infinity}";
    let e = serde_json::from_str::<serde_json::Value>(text).unwrap_err();
    assert!(json_error(text, &e).contains("non-finite"), "{}", json_error(text, &e));
    // Other syntax errors keep serde's message alone.
    let text = "{\"a\": tru}";
    let e = serde_json::from_str::<serde_json::Value>(text).unwrap_err();
    assert_eq!(json_error(text, &e), e.to_string());
}

#[cfg(unix)]
#[test]
fn nested_folders_are_found_through_links_and_missing_parts() {
    let d = temp("nested");
    let data = d.join("data");
    std::fs::create_dir_all(&data).unwrap();
    std::os::unix::fs::symlink(&data, d.join("alias")).unwrap();
    assert!(nested(&data.join("model"), &data));
    assert!(nested(&d.join("alias/new/deeper"), &data), "through a link, into parts that do not exist");
    assert!(nested(&data, &data.join("x/..")));
    assert!(nested(&d, &data), "an output that holds the input");
    assert!(!nested(&d.join("models"), &data));
    assert!(!nested(&d.join("data-2"), &data), "a sibling whose name starts the same");
}

#[test]
fn a_set_that_names_its_own_entries_replaces_them_and_keeps_the_rest() {
    let d = temp("owning");
    let out = d.join("images");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("007.png"), b"old").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let ours = |name: &str| name.ends_with(".png");
    let set = OutputFolder::begin_owning(&out, ours).unwrap();
    std::fs::write(set.path().join("000.png"), b"new").unwrap();
    set.commit().unwrap();
    assert_eq!(std::fs::read(out.join("000.png")).unwrap(), b"new");
    assert!(!out.join("007.png").exists(), "the old set's own entry is gone");
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
}
