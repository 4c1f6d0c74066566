//! A document's URI as the file path its relative paths resolve against
//! (`file "../robots/ur5e.urdf"` in `plant urdf`): `file:` URIs decoded
//! (percent-escapes, a host as a UNC share, a Windows drive letter), and an
//! unsaved document (`untitled:Untitled-1`) placed in the workspace root.

use std::path::{Path, PathBuf};

/// `%XX` escapes decoded to bytes, then to text (bytes that are not UTF-8
/// kept lossily: such a path cannot be opened anyway).
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The path of a `file:` URI, as this platform writes it (`windows` says
/// whether it is Windows, for the tests): `file:///home/a%20b/x.task` →
/// `/home/a b/x.task`; `file:///c%3A/Users/x.task` → `c:/Users/x.task` on
/// Windows; `file://server/share/x.task` → `//server/share/x.task`. `None`
/// for another scheme.
pub(super) fn file_path_on(uri: &str, windows: bool) -> Option<String> {
    let rest = uri
        .get(..5)
        .filter(|s| s.eq_ignore_ascii_case("file:"))
        .map(|_| &uri[5..])?;
    // no query or fragment in a file path
    let rest = rest.split(['?', '#']).next().unwrap_or("");
    let path = match rest.strip_prefix("//") {
        Some(after) => {
            let (host, path) = after.split_at(after.find('/').unwrap_or(after.len()));
            if host.is_empty() || host.eq_ignore_ascii_case("localhost") {
                percent_decode(path)
            } else {
                format!("//{}{}", percent_decode(host), percent_decode(path))
            }
        }
        None => percent_decode(rest),
    };
    let drive = |p: &str| {
        let b = p.as_bytes();
        b.len() >= 3 && b[0] == b'/' && b[1].is_ascii_alphabetic() && b[2] == b':'
    };
    Some(if windows && drive(&path) {
        path[1..].to_string()
    } else {
        path
    })
}

/// [`file_path_on`] on this platform, as a path.
pub(super) fn file_path(uri: &str) -> Option<PathBuf> {
    file_path_on(uri, cfg!(windows)).map(PathBuf::from)
}

/// The path a document's analysis uses: its file's, or, for a document
/// that is not a file (unsaved), a name in the workspace root (the current
/// directory without one), so that `robots/ur5e.urdf` resolves there.
pub(super) fn document_path(uri: &str, root: Option<&Path>) -> String {
    if let Some(p) = file_path(uri) {
        return p.display().to_string();
    }
    // `untitled:Untitled-1` → Untitled-1; any separator in it dropped
    let name: String = uri
        .rsplit([':', '/', '\\'])
        .next()
        .map(percent_decode)
        .unwrap_or_default()
        .chars()
        .filter(|c| !matches!(c, '/' | '\\') && !c.is_control())
        .collect();
    let name = if name.is_empty() || name == "." || name == ".." {
        "untitled".to_string()
    } else {
        name
    };
    root.unwrap_or(Path::new("."))
        .join(name)
        .display()
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_are_decoded_as_each_platform_writes_paths() {
        let p = |u: &str, w: bool| file_path_on(u, w);
        assert_eq!(
            p("file:///home/me/peg.task", false).as_deref(),
            Some("/home/me/peg.task")
        );
        assert_eq!(
            p("file:///home/me/my%20tasks/%C2%B5.task", false).as_deref(),
            Some("/home/me/my tasks/µ.task")
        );
        assert_eq!(
            p("file://localhost/tmp/a.task", false).as_deref(),
            Some("/tmp/a.task")
        );
        assert_eq!(
            p("FILE:///tmp/a.task", false).as_deref(),
            Some("/tmp/a.task")
        );
        assert_eq!(
            p("file:///c%3A/Users/me/peg.task", true).as_deref(),
            Some("c:/Users/me/peg.task")
        );
        assert_eq!(
            p("file:///C:/Users/me/peg.task", true).as_deref(),
            Some("C:/Users/me/peg.task")
        );
        // on Unix a drive letter is only a folder's name
        assert_eq!(
            p("file:///c%3A/x.task", false).as_deref(),
            Some("/c:/x.task")
        );
        assert_eq!(
            p("file://server/share/peg.task", true).as_deref(),
            Some("//server/share/peg.task")
        );
        // a stray % is kept
        assert_eq!(p("file:///a%2/b%zz", false).as_deref(), Some("/a%2/b%zz"));
        assert_eq!(p("untitled:Untitled-1", false), None);
    }

    #[test]
    fn an_unsaved_document_is_placed_in_the_workspace_root() {
        let root = Path::new("/work/cell");
        assert_eq!(
            document_path("untitled:Untitled-1", Some(root)),
            "/work/cell/Untitled-1"
        );
        assert_eq!(
            document_path("untitled:../../etc", Some(root)),
            "/work/cell/etc"
        );
        assert_eq!(
            document_path("untitled:", Some(root)),
            "/work/cell/untitled"
        );
        assert_eq!(
            document_path("file:///tmp/a.task", Some(root)),
            "/tmp/a.task"
        );
    }
}
