//! End to end: `tendon play` opens a real window under Xvfb, an ImageMagick screenshot
//! of the screen shows the editor's panels around the rendered character, and the
//! program closes by itself and reports its frame time.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Kills Xvfb when the test ends, however it ends.
struct Server(std::process::Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn tendon_play_opens_a_window_that_shows_the_editor_and_the_character() {
    let missing: Vec<&str> = ["Xvfb", "import"]
        .into_iter()
        .filter(|t| !have(t))
        .collect();
    if !missing.is_empty() {
        assert!(
            std::env::var("TENDON_REQUIRE_DISPLAY").as_deref() != Ok("1"),
            "missing {missing:?} (packages xvfb imagemagick x11-utils)"
        );
        println!("skipped: no {missing:?} (install xvfb imagemagick x11-utils)");
        return;
    }
    // Xvfb picks a free display and writes its number once it accepts connections (a
    // fixed number can meet a stale lock left by an earlier run).
    let mut server = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1024x768x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut ready = String::new();
    let stdout = server.stdout.take().unwrap();
    let _server = Server(server);
    std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut ready).unwrap();
    let display = format!(":{}", ready.trim());
    assert!(display.len() > 1, "Xvfb did not start");
    let runtime = std::env::temp_dir().join(format!("tendon-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&runtime).unwrap();
    // What the README's picture shows: the Fox running in the viewer.
    let fox = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/Fox.glb");
    let mut play = Command::new(env!("CARGO_BIN_EXE_tendon"))
        .args(["play", fox, "--clip", "Run", "--size", "1024x768"])
        .args(["--exit-after", "8", "--announce-frames", "5"])
        .env("DISPLAY", &display)
        .env("XDG_RUNTIME_DIR", &runtime)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the program says it has drawn five frames (the window can be slow to
    // open on a loaded 2-core machine), then screenshot at once.
    let (said, heard) = std::sync::mpsc::channel::<String>();
    let stderr = play.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            all.push_str(&line);
            all.push('\n');
            let _ = said.send(line);
        }
        all
    });
    let start = Instant::now();
    loop {
        match heard.recv_timeout(Duration::from_millis(200)) {
            Ok(line) if line == "drew 5 frames" => break,
            Ok(_) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                let status = play.wait().unwrap();
                panic!(
                    "tendon play ended ({status}) before drawing five frames: {}",
                    reader.join().unwrap_or_default()
                );
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no frames were drawn"
        );
    }
    let shot = std::env::temp_dir().join(format!("tendon-window-{}.png", std::process::id()));
    let status = Command::new("import")
        .args(["-display", &display, "-window", "root"])
        .arg(&shot)
        .status()
        .unwrap();
    assert!(status.success());
    let out = play.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}{}", reader.join().unwrap_or_default());
    assert!(out.status.success());
    assert!(stdout.contains("frames in") && stdout.contains("ms per frame"));

    let img = tendon::render::image::open(&shot).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (1024, 768));
    let count = |x0: u32, y0: u32, x1: u32, y1: u32, want: &dyn Fn([u8; 4]) -> bool| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| want(img.get_pixel(x, y).0))
            .count()
    };
    let skin = |c: [u8; 4]| c[0] as i32 > c[2] as i32 + 40 && c[0] > 120;
    let text = |c: [u8; 4]| c.iter().take(3).all(|&v| v > 150);
    // The Fox, lit and orange, fills part of the viewport between the panels.
    let body = count(250, 60, 800, 650, &skin);
    // The panels carry text: the toolbar at the top and the timeline at the bottom.
    let toolbar = count(0, 0, 1024, 24, &text);
    let timeline = count(0, 690, 1024, 768, &text);
    println!("skin pixels {body}, toolbar text {toolbar}, timeline text {timeline}");
    assert!(body > 5000, "the character is drawn");
    assert!(
        toolbar > 100 && timeline > 100,
        "the editor's panels are drawn"
    );
}
