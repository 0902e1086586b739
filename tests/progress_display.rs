//! The progress display of `reproduce` on a real terminal (issue 15): the three tests' bars are
//! drawn together, no bar is ever on the screen twice, and every summary line is on the final
//! screen exactly once (the bug: one bar drawn twice and a summary line overwritten by a
//! redraw). The binary runs with its stderr on a pseudo-terminal (`openpty`, 200 columns, so
//! nothing wraps); a small terminal emulator replays what it wrote (carriage return, newline,
//! cursor up/down, erase line, erase to the end of the screen) and checks the screen after
//! every newline and every escape sequence.

mod support;
use std::io::Read;
use std::os::fd::{FromRawFd, OwnedFd};
use std::process::{Command, Stdio};
use support::repo;

const COLS: usize = 200;

/// A screen of lines and a cursor: enough of a VT100 for indicatif's drawing.
struct Screen {
    lines: Vec<Vec<char>>,
    row: usize,
    col: usize,
}

impl Screen {
    fn new() -> Screen {
        Screen {
            lines: vec![Vec::new()],
            row: 0,
            col: 0,
        }
    }

    fn line(&mut self) -> &mut Vec<char> {
        while self.lines.len() <= self.row {
            self.lines.push(Vec::new());
        }
        &mut self.lines[self.row]
    }

    fn put(&mut self, c: char) {
        if self.col >= COLS {
            self.row += 1;
            self.col = 0;
        }
        let col = self.col;
        let line = self.line();
        if line.len() <= col {
            line.resize(col + 1, ' ');
        }
        line[col] = c;
        self.col += 1;
    }

    /// Applies a CSI sequence with parameter `p` and final byte `f`.
    fn csi(&mut self, p: &str, f: char) {
        let n = p
            .trim_start_matches('?')
            .parse::<usize>()
            .unwrap_or(1)
            .max(1);
        match f {
            'A' => self.row = self.row.saturating_sub(n),
            'B' => self.row += n,
            'G' => self.col = n - 1,
            'K' => {
                let col = self.col;
                let whole = p == "2";
                let line = self.line();
                if whole {
                    line.clear();
                } else {
                    line.truncate(col);
                }
            }
            'J' => {
                let (row, col) = (self.row, self.col);
                self.line().truncate(col);
                self.lines.truncate(row + 1);
            }
            _ => {} // cursor visibility, colours: no effect on the text
        }
    }

    /// The screen's non-empty lines, trailing blanks removed.
    fn text(&self) -> Vec<String> {
        self.lines
            .iter()
            .map(|l| l.iter().collect::<String>().trim_end().to_string())
            .filter(|l| !l.is_empty())
            .collect()
    }
}

/// Replays `raw`, calling `check` on the screen after every newline and escape sequence.
fn replay(raw: &str, mut check: impl FnMut(&Screen)) -> Screen {
    let mut s = Screen::new();
    let mut chars = raw.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\r' => s.col = 0,
            '\n' => {
                s.row += 1;
                s.line();
                check(&s);
            }
            '\x1b' if chars.peek() == Some(&'[') => {
                chars.next();
                let mut p = String::new();
                while let Some(&d) = chars.peek() {
                    chars.next();
                    if d.is_ascii_alphabetic() {
                        s.csi(&p, d);
                        break;
                    }
                    p.push(d);
                }
                check(&s);
            }
            c if !c.is_control() => s.put(c),
            _ => {}
        }
    }
    s
}

/// Runs `frostdem ARGS` in `dir` with stderr on a new pseudo-terminal; returns (exit code,
/// everything written to the terminal).
fn run_on_terminal(dir: &std::path::Path, args: &[&str]) -> (i32, String) {
    let (mut master, mut slave) = (0, 0);
    let ws = libc::winsize {
        ws_row: 50,
        ws_col: COLS as u16,
        ws_xpixel: 0,
        ws_ypixel: 0,
    };
    // SAFETY: openpty writes two new descriptors into `master` and `slave`.
    let rc = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            &ws,
        )
    };
    assert_eq!(rc, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: both descriptors are new and owned here.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_frostdem"));
    cmd.args(args)
        .current_dir(dir)
        .env("XDG_CACHE_HOME", dir.join("cache"))
        .env_remove("HOME")
        .env("TERM", "xterm")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::from(slave));
    let mut child = cmd.spawn().expect("the binary runs");
    drop(cmd); // closes this process's copy of the slave: the master reads EIO at the end
    let reader = std::thread::spawn(move || {
        let mut f = std::fs::File::from(master);
        let mut out = Vec::new();
        let mut buf = [0u8; 4096];
        loop {
            match f.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(k) => out.extend_from_slice(&buf[..k]),
            }
        }
        out
    });
    let status = child.wait().unwrap();
    let raw = reader.join().unwrap();
    (
        status.code().unwrap_or(-1),
        String::from_utf8_lossy(&raw).into_owned(),
    )
}

#[test]
fn reproduce_draws_each_bar_once_and_keeps_every_summary_line() {
    let dir = tempfile::tempdir().unwrap();
    let packing = repo().join("fixtures/small-column.json");
    let (code, raw) = run_on_terminal(
        dir.path(),
        &[
            "reproduce",
            "--packing",
            packing.to_str().unwrap(),
            "--minutes",
            "60",
            "--scheme",
            "implicit",
            "--dt",
            "10",
            "--out",
            "rep",
        ],
    );
    assert_eq!(code, 0, "{raw}");
    let labels = ["\u{2212}5 °C", "\u{2212}7 °C", "\u{2212}10 °C"];
    let mut frames_with_bars = 0;
    let screen = replay(&raw, |s| {
        let text = s.text();
        let mut any = false;
        for l in labels {
            let bars = text
                .iter()
                .filter(|t| t.trim_start().starts_with(&format!("{l} [")))
                .count();
            assert!(
                bars <= 1,
                "the {l} bar is on the screen {bars} times:\n{}",
                text.join("\n")
            );
            any |= bars == 1;
        }
        frames_with_bars += any as usize;
    });
    assert!(
        frames_with_bars > 0,
        "no bar was ever drawn (stderr not a terminal?):\n{raw}"
    );
    let text = screen.text();
    let all = text.join("\n");
    for l in labels {
        let summaries = text
            .iter()
            .filter(|t| t.starts_with(&format!("{l}: implicit scheme")))
            .count();
        assert_eq!(
            summaries, 1,
            "{l}: summary lines on the final screen:\n{all}"
        );
        assert!(
            !text
                .iter()
                .any(|t| t.trim_start().starts_with(&format!("{l} ["))),
            "the {l} bar is left on the final screen:\n{all}"
        );
    }
    // Every line on the final screen once (the top-plate note is printed once for the three).
    for (k, t) in text.iter().enumerate() {
        assert!(!text[..k].contains(t), "line twice: {t}\n{all}");
    }
}
