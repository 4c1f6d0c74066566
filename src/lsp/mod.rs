//! `taskframe lsp`: a language server over stdio (rust-analyzer's
//! `lsp-server` scaffold and `lsp-types`), reusing the parser, the analysis
//! and the compiler: the diagnostics `lint` gives, where the user types.
//!
//! - **Diagnostics** on open (at once) and on change (after [`DEBOUNCE`]
//!   without a further change): lint's, with their rule code, severity,
//!   secondary labels as related information and the help in the message.
//! - **Hover**: a quantity in SI and as written, a unit's dimension, an axis
//!   variable's mode in its phase (from the compiled artifact), a phase's σ
//!   and bias wrench, a name's declaration, a diagnostic's rule.
//! - **Completion**: block keywords and the properties of the block the
//!   cursor is in (with units), features after `PART.`, signals in
//!   conditions, phase names after `->`.
//! - **Definition, references, rename** of tasks, frames, phases,
//!   environments, tools and named values ([`index`]); the **outline**.
//! - **Quick fixes**: a did-you-mean replaced, a motion commanded where the
//!   contact fixes it removed.
//! - **Semantic tokens** from the parse tree ([`crate::syntax::tokens`]).
//! - **Positions** in UTF-16 code units, or UTF-8 bytes when the client
//!   offers them ([`pos`]).
//!
//! lsp-server and lsp-types do not leave this module.

mod features;
mod index;
mod pos;
pub mod transport;
mod uri;

use crate::diagnostic::{Diagnostic, Severity};
use crate::model::artifact::CompiledTask;
use crate::model::task::CheckedTask;
use crate::source::SourceFile;
use crate::syntax::ast::Ast;
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types as lt;
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// How long a document must go unchanged before it is analysed again.
pub const DEBOUNCE: Duration = Duration::from_millis(40);

/// Why the server stopped before an orderly shutdown.
#[derive(Debug)]
pub struct LspError(pub String);

impl std::fmt::Display for LspError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "language server: {}", self.0)
    }
}

impl std::error::Error for LspError {}

impl crate::model::outcome::ExitStatus for LspError {
    fn exit_code(&self) -> u8 {
        1
    }
}

fn err(e: impl std::fmt::Display) -> LspError {
    LspError(e.to_string())
}

/// Serve on stdin/stdout until the client shuts the server down: the
/// messages read by [`transport::Reader`] on a thread of their own, the
/// answers written on another, which is joined before returning so that
/// every answer (the shutdown's too) is written.
pub fn run_stdio() -> Result<(), LspError> {
    let (conn, io) = Connection::memory();
    let Connection { sender, receiver } = io;
    // the reader ends at the end of input or after `exit`; it is not joined
    // (a client that keeps stdin open after `exit` must not hold the server)
    std::thread::spawn(move || {
        let mut r = transport::Reader::new(std::io::stdin().lock());
        while let Some(m) = r.read().into_message() {
            let exit = matches!(&m, Message::Notification(n) if n.method == "exit");
            if sender.send(m).is_err() || exit {
                break;
            }
        }
    });
    let writer = std::thread::spawn(move || -> std::io::Result<()> {
        let mut out = std::io::BufWriter::new(std::io::stdout().lock());
        for m in receiver {
            transport::write(&mut out, &m)?;
        }
        Ok(())
    });
    let served = serve(&conn);
    drop(conn);
    let written = writer.join();
    served?;
    match written {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(err(e)),
        Err(_) => Err(err("the writer thread failed")),
    }
}

/// One open document and what its last analysis found.
pub(crate) struct Doc {
    pub(crate) uri: lt::Uri,
    pub(crate) file: SourceFile,
    pub(crate) lines: pos::Lines,
    pub(crate) diagnostics: Vec<Diagnostic>,
    pub(crate) tasks: Vec<CheckedTask>,
    /// The AST and its names; from the last text that parsed, so that
    /// completion and navigation work on a half-typed line.
    pub(crate) ast: Ast,
    pub(crate) index: index::Index,
    /// Compiled on demand (hover), per task.
    compiled: Vec<Option<CompiledTask>>,
}

impl Doc {
    /// A document analysed. `path` is where the file is (its URI decoded, or
    /// a name in the workspace root for an unsaved one): the files it names
    /// are found relative to it. A defect of the analysis (a panic) is this
    /// document's one diagnostic, not the editor's lost server.
    fn new(uri: lt::Uri, path: String, text: String, utf8: bool, previous: Option<Doc>) -> Doc {
        let file = SourceFile::new(path, text);
        let lines = pos::Lines::new(&file.text, utf8);
        let analysed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let (ast, parse_errors) = crate::syntax::parse(&file);
            let parsed = parse_errors.is_empty();
            let a = crate::driver::lint_parsed(&file, &ast, parse_errors);
            (ast, parsed, a)
        }));
        let (ast, parsed, a) = match analysed {
            Ok(x) => x,
            Err(_) => {
                let d = Diagnostic::new(
                    crate::rules::SYNTAX,
                    crate::source::Span::new(0, 0),
                    "taskframe's analysis failed on this document (a defect: please report it with the file)".to_string(),
                )
                .help("`taskframe lint` on the saved file shows whether the command line fails too");
                let a = crate::analysis::Analysis {
                    tasks: Vec::new(),
                    diagnostics: vec![d],
                };
                (Ast::default(), false, a)
            }
        };
        let (ast, index) = match previous {
            Some(p) if !parsed => (p.ast, p.index),
            _ => {
                let ix = index::Index::of(&ast);
                (ast, ix)
            }
        };
        let compiled = vec![None; a.tasks.len()];
        Doc {
            uri,
            file,
            lines,
            diagnostics: a.diagnostics,
            tasks: a.tasks,
            ast,
            index,
            compiled,
        }
    }

    pub(crate) fn text(&self) -> &str {
        &self.file.text
    }

    /// The compiled artifact of the task named `name`, compiled once.
    pub(crate) fn compiled(&mut self, name: &str) -> Option<&CompiledTask> {
        let i = self.tasks.iter().position(|t| t.name == name)?;
        if self.compiled[i].is_none() {
            let (c, _) = crate::driver::compile(&self.tasks[i], &self.file);
            self.compiled[i] = Some(c);
        }
        self.compiled[i].as_ref()
    }
}

struct Server<'a> {
    conn: &'a Connection,
    utf8: bool,
    /// The workspace's folder (an unsaved document's files are found there).
    root: Option<std::path::PathBuf>,
    /// `shutdown` was answered: requests now get an error, `exit` ends.
    shutting_down: bool,
    docs: HashMap<String, Doc>,
    /// Text received but not analysed yet, and when to analyse it.
    pending: HashMap<String, (lt::Uri, String, Instant)>,
}

fn capabilities(utf8: bool) -> lt::ServerCapabilities {
    lt::ServerCapabilities {
        position_encoding: Some(if utf8 {
            lt::PositionEncodingKind::UTF8
        } else {
            lt::PositionEncodingKind::UTF16
        }),
        text_document_sync: Some(lt::TextDocumentSyncCapability::Kind(
            lt::TextDocumentSyncKind::FULL,
        )),
        hover_provider: Some(lt::HoverProviderCapability::Simple(true)),
        completion_provider: Some(lt::CompletionOptions {
            trigger_characters: Some(vec![".".into(), ">".into(), " ".into()]),
            ..Default::default()
        }),
        definition_provider: Some(lt::OneOf::Left(true)),
        references_provider: Some(lt::OneOf::Left(true)),
        rename_provider: Some(lt::OneOf::Right(lt::RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: Default::default(),
        })),
        document_symbol_provider: Some(lt::OneOf::Left(true)),
        code_action_provider: Some(lt::CodeActionProviderCapability::Options(
            lt::CodeActionOptions {
                code_action_kinds: Some(vec![lt::CodeActionKind::QUICKFIX]),
                ..Default::default()
            },
        )),
        semantic_tokens_provider: Some(
            lt::SemanticTokensServerCapabilities::SemanticTokensOptions(
                lt::SemanticTokensOptions {
                    legend: features::legend(),
                    full: Some(lt::SemanticTokensFullOptions::Bool(true)),
                    range: None,
                    work_done_progress_options: Default::default(),
                },
            ),
        ),
        ..Default::default()
    }
}

/// Whether the client offers UTF-8 positions (then the server uses them).
fn offers_utf8(init: &lt::InitializeParams) -> bool {
    init.capabilities
        .general
        .as_ref()
        .and_then(|g| g.position_encodings.as_ref())
        .is_some_and(|e| e.contains(&lt::PositionEncodingKind::UTF8))
}

/// The client's `initialize`: answered with an error while its params are
/// not `InitializeParams` (the client may try again); a request before it is
/// `ServerNotInitialized`, a notification before it dropped, `exit` the end
/// (`None`).
fn initialize(conn: &Connection) -> Result<Option<lt::InitializeParams>, LspError> {
    let send = |m: Message| conn.sender.send(m).map_err(err);
    for msg in &conn.receiver {
        match msg {
            Message::Request(req) if req.method == "initialize" => {
                match serde_json::from_value::<lt::InitializeParams>(req.params) {
                    Ok(init) => {
                        let result = lt::InitializeResult {
                            capabilities: capabilities(offers_utf8(&init)),
                            server_info: Some(lt::ServerInfo {
                                name: "taskframe".into(),
                                version: Some(env!("CARGO_PKG_VERSION").into()),
                            }),
                        };
                        let value = serde_json::to_value(result).map_err(err)?;
                        send(Message::Response(Response::new_ok(req.id, value)))?;
                        return Ok(Some(init));
                    }
                    Err(e) => send(Message::Response(Response::new_err(
                        req.id,
                        ErrorCode::InvalidParams as i32,
                        format!("`initialize` params: {e}"),
                    )))?,
                }
            }
            Message::Request(req) => send(Message::Response(Response::new_err(
                req.id,
                ErrorCode::ServerNotInitialized as i32,
                format!("`{}` before `initialize`", req.method),
            )))?,
            Message::Notification(n) if n.method == "exit" => return Ok(None),
            Message::Notification(n) if n.method == transport::INVALID => invalid(conn, n.params)?,
            Message::Notification(_) | Message::Response(_) => {}
        }
    }
    Ok(None)
}

/// A message the transport could not read ([`transport::INVALID`]):
/// answered as an error response when it had an id, else logged to the
/// client (`window/logMessage`).
fn invalid(conn: &Connection, params: serde_json::Value) -> Result<(), LspError> {
    let message = params["message"]
        .as_str()
        .unwrap_or("an invalid message")
        .to_string();
    let code = params["code"]
        .as_i64()
        .unwrap_or(ErrorCode::ParseError as i64) as i32;
    let m = match serde_json::from_value::<lsp_server::RequestId>(params["id"].clone()) {
        Ok(id) => Message::Response(Response::new_err(id, code, message)),
        Err(_) => Message::Notification(Notification::new(
            "window/logMessage".into(),
            lt::LogMessageParams {
                typ: lt::MessageType::ERROR,
                message: format!("taskframe: ignored a message: {message}"),
            },
        )),
    };
    conn.sender.send(m).map_err(err)
}

/// The server's loop on a connection: initialize, then requests and
/// notifications until `exit`. Nothing a client sends ends it but `exit`
/// (or the end of its input): a message that is not one is answered or
/// logged, params that do not parse are that request's error or that
/// notification's log line, and after `shutdown` requests are refused
/// until `exit` comes.
pub fn serve(conn: &Connection) -> Result<(), LspError> {
    let Some(init) = initialize(conn)? else {
        return Ok(());
    };
    let utf8 = offers_utf8(&init);
    #[allow(deprecated)] // root_uri: the fallback of clients without workspace folders
    let root = init
        .workspace_folders
        .as_ref()
        .and_then(|f| f.first())
        .map(|f| f.uri.clone())
        .or(init.root_uri.clone())
        .and_then(|u| uri::file_path(u.as_str()));
    let mut s = Server {
        conn,
        utf8,
        root,
        shutting_down: false,
        docs: HashMap::new(),
        pending: HashMap::new(),
    };
    loop {
        let due = s.pending.values().map(|p| p.2).min();
        let msg = match due {
            Some(at) => {
                match conn
                    .receiver
                    .recv_timeout(at.saturating_duration_since(Instant::now()))
                {
                    Ok(m) => Some(m),
                    Err(crossbeam_timeout) if crossbeam_timeout.is_timeout() => None,
                    Err(_) => return Ok(()),
                }
            }
            None => match conn.receiver.recv() {
                Ok(m) => Some(m),
                Err(_) => return Ok(()),
            },
        };
        match msg {
            None => s.analyse_due(false)?,
            Some(Message::Request(req)) if s.shutting_down => {
                s.send(Message::Response(Response::new_err(
                    req.id,
                    ErrorCode::InvalidRequest as i32,
                    format!(
                        "`{}` after `shutdown`: the server only waits for `exit`",
                        req.method
                    ),
                )))?;
            }
            Some(Message::Request(req)) if req.method == "shutdown" => {
                s.shutting_down = true;
                s.pending.clear();
                s.send(Message::Response(Response::new_ok(req.id, ())))?;
            }
            Some(Message::Request(req)) => s.request(req)?,
            Some(Message::Notification(n)) if n.method == "exit" => return Ok(()),
            Some(Message::Notification(n)) if n.method == transport::INVALID => {
                invalid(conn, n.params)?
            }
            Some(Message::Notification(_)) if s.shutting_down => {}
            Some(Message::Notification(n)) => s.notification(n)?,
            Some(Message::Response(_)) => {}
        }
    }
}

impl Server<'_> {
    fn send(&self, m: Message) -> Result<(), LspError> {
        self.conn.sender.send(m).map_err(err)
    }

    /// Analyse the pending documents whose time has come (or all of them,
    /// before a request reads one) and publish their diagnostics.
    fn analyse_due(&mut self, all: bool) -> Result<(), LspError> {
        let now = Instant::now();
        let due: Vec<String> = self
            .pending
            .iter()
            .filter(|(_, p)| all || p.2 <= now)
            .map(|(k, _)| k.clone())
            .collect();
        for key in due {
            if let Some((uri, text, _)) = self.pending.remove(&key) {
                let previous = self.docs.remove(&key);
                let path = self.path_of(&uri);
                let doc = Doc::new(uri, path, text, self.utf8, previous);
                self.publish(&doc)?;
                self.docs.insert(key, doc);
            }
        }
        Ok(())
    }

    fn publish(&self, doc: &Doc) -> Result<(), LspError> {
        let params = lt::PublishDiagnosticsParams {
            uri: doc.uri.clone(),
            diagnostics: doc
                .diagnostics
                .iter()
                .map(|d| features::diagnostic(doc, d))
                .collect(),
            version: None,
        };
        self.send(Message::Notification(Notification::new(
            "textDocument/publishDiagnostics".into(),
            params,
        )))
    }

    /// Where a document's file is, for the files it names.
    fn path_of(&self, uri: &lt::Uri) -> String {
        uri::document_path(uri.as_str(), self.root.as_deref())
    }

    /// A notification's params, or a line in the client's log saying why
    /// they are not (a notification has no answer to carry an error).
    fn params<P: serde::de::DeserializeOwned>(
        &self,
        n: &Notification,
    ) -> Result<Option<P>, LspError> {
        match serde_json::from_value(n.params.clone()) {
            Ok(p) => Ok(Some(p)),
            Err(e) => {
                let message = format!("ignored `{}`: its params: {e}", n.method);
                invalid(self.conn, serde_json::json!({ "message": message }))?;
                Ok(None)
            }
        }
    }

    fn notification(&mut self, n: Notification) -> Result<(), LspError> {
        match n.method.as_str() {
            "textDocument/didOpen" => {
                let Some(p) = self.params::<lt::DidOpenTextDocumentParams>(&n)? else {
                    return Ok(());
                };
                let key = p.text_document.uri.as_str().to_string();
                self.pending.remove(&key);
                let path = self.path_of(&p.text_document.uri);
                let doc = Doc::new(
                    p.text_document.uri,
                    path,
                    p.text_document.text,
                    self.utf8,
                    None,
                );
                self.publish(&doc)?;
                self.docs.insert(key, doc);
            }
            "textDocument/didChange" => {
                let Some(p) = self.params::<lt::DidChangeTextDocumentParams>(&n)? else {
                    return Ok(());
                };
                // full sync: the last change is the whole text
                if let Some(c) = p.content_changes.into_iter().last() {
                    let key = p.text_document.uri.as_str().to_string();
                    self.pending.insert(
                        key,
                        (p.text_document.uri, c.text, Instant::now() + DEBOUNCE),
                    );
                }
            }
            "textDocument/didClose" => {
                let Some(p) = self.params::<lt::DidCloseTextDocumentParams>(&n)? else {
                    return Ok(());
                };
                let key = p.text_document.uri.as_str().to_string();
                self.pending.remove(&key);
                self.docs.remove(&key);
                self.send(Message::Notification(Notification::new(
                    "textDocument/publishDiagnostics".into(),
                    lt::PublishDiagnosticsParams {
                        uri: p.text_document.uri,
                        diagnostics: Vec::new(),
                        version: None,
                    },
                )))?;
            }
            _ => {}
        }
        Ok(())
    }

    fn request(&mut self, req: Request) -> Result<(), LspError> {
        // a request reads the text the editor shows: analyse it first
        self.analyse_due(true)?;
        let id = req.id.clone();
        let method = req.method.clone();
        // a defect in one answer is that request's error, not the editor's lost server
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.dispatch(req)))
            .unwrap_or_else(|_| {
                Err((
                    ErrorCode::InternalError,
                    format!("taskframe's language server failed on `{method}` (a defect: please report it)"),
                ))
            });
        let response = match result {
            Ok(v) => Response::new_ok(id, v),
            Err((code, message)) => Response::new_err(id, code as i32, message),
        };
        self.send(Message::Response(response))
    }

    fn doc(&mut self, uri: &lt::Uri) -> Result<&mut Doc, (ErrorCode, String)> {
        self.docs.get_mut(uri.as_str()).ok_or((
            ErrorCode::InvalidParams,
            format!("{} is not open", uri.as_str()),
        ))
    }

    fn dispatch(&mut self, req: Request) -> Result<serde_json::Value, (ErrorCode, String)> {
        fn params<P: serde::de::DeserializeOwned>(
            v: serde_json::Value,
        ) -> Result<P, (ErrorCode, String)> {
            serde_json::from_value(v).map_err(|e| (ErrorCode::InvalidParams, e.to_string()))
        }
        fn json(v: impl serde::Serialize) -> Result<serde_json::Value, (ErrorCode, String)> {
            serde_json::to_value(v).map_err(|e| (ErrorCode::InternalError, e.to_string()))
        }
        let Request {
            method, params: p, ..
        } = req;
        match method.as_str() {
            "textDocument/hover" => {
                let p: lt::HoverParams = params(p)?;
                let tp = p.text_document_position_params;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::hover(doc, tp.position))
            }
            "textDocument/completion" => {
                let p: lt::CompletionParams = params(p)?;
                let tp = p.text_document_position;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::complete(doc, tp.position))
            }
            "textDocument/definition" => {
                let p: lt::GotoDefinitionParams = params(p)?;
                let tp = p.text_document_position_params;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::definition(doc, tp.position))
            }
            "textDocument/references" => {
                let p: lt::ReferenceParams = params(p)?;
                let tp = p.text_document_position;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::references(
                    doc,
                    tp.position,
                    p.context.include_declaration,
                ))
            }
            "textDocument/prepareRename" => {
                let p: lt::TextDocumentPositionParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::prepare_rename(doc, p.position))
            }
            "textDocument/rename" => {
                let p: lt::RenameParams = params(p)?;
                let tp = p.text_document_position;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::rename(doc, tp.position, &p.new_name)?)
            }
            "textDocument/documentSymbol" => {
                let p: lt::DocumentSymbolParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::symbols(doc))
            }
            "textDocument/codeAction" => {
                let p: lt::CodeActionParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::code_actions(doc, p.range))
            }
            "textDocument/semanticTokens/full" => {
                let p: lt::SemanticTokensParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::semantic_tokens(doc))
            }
            other => Err((
                ErrorCode::MethodNotFound,
                format!("taskframe's language server does not answer `{other}`"),
            )),
        }
    }
}

/// An LSP severity for a diagnostic's.
fn severity(s: Severity) -> lt::DiagnosticSeverity {
    match s {
        Severity::Error => lt::DiagnosticSeverity::ERROR,
        Severity::Warning => lt::DiagnosticSeverity::WARNING,
    }
}

/// A server on an in-memory connection, for the benchmark: the time from
/// a `didChange` to its `publishDiagnostics`, as an editor sees it.
#[doc(hidden)]
pub struct BenchSession {
    client: Connection,
    server: Option<std::thread::JoinHandle<Result<(), LspError>>>,
    version: i32,
    uri: lt::Uri,
}

impl BenchSession {
    pub fn new(text: &str) -> BenchSession {
        let (server, client) = Connection::memory();
        let handle = std::thread::spawn(move || serve(&server));
        let init = serde_json::json!({ "processId": null, "rootUri": null, "capabilities": {} });
        let req = Request::new(1.into(), "initialize".into(), init);
        client
            .sender
            .send(Message::Request(req))
            .expect("the server runs");
        let _ = client.receiver.recv();
        let done = Notification::new("initialized".into(), serde_json::json!({}));
        client
            .sender
            .send(Message::Notification(done))
            .expect("the server runs");
        let uri: lt::Uri = "file:///bench.task".parse().expect("a valid URI");
        let open = lt::DidOpenTextDocumentParams {
            text_document: lt::TextDocumentItem::new(
                uri.clone(),
                "taskframe".into(),
                1,
                text.into(),
            ),
        };
        let s = BenchSession {
            client,
            server: Some(handle),
            version: 1,
            uri,
        };
        s.send("textDocument/didOpen", open);
        s.wait_published();
        s
    }

    fn send(&self, method: &str, params: impl serde::Serialize) {
        let n = Notification::new(method.into(), params);
        self.client
            .sender
            .send(Message::Notification(n))
            .expect("the server runs");
    }

    fn wait_published(&self) {
        while let Ok(m) = self.client.receiver.recv() {
            if let Message::Notification(n) = m
                && n.method == "textDocument/publishDiagnostics"
            {
                return;
            }
        }
    }

    /// Send the whole new text as a change; the time until its diagnostics
    /// arrive (including the debounce).
    pub fn change(&mut self, text: &str) -> Duration {
        self.version += 1;
        let p = lt::DidChangeTextDocumentParams {
            text_document: lt::VersionedTextDocumentIdentifier::new(self.uri.clone(), self.version),
            content_changes: vec![lt::TextDocumentContentChangeEvent {
                range: None,
                range_length: None,
                text: text.into(),
            }],
        };
        let start = Instant::now();
        self.send("textDocument/didChange", p);
        self.wait_published();
        start.elapsed()
    }
}

impl Drop for BenchSession {
    fn drop(&mut self) {
        let req = Request::new(2.into(), "shutdown".into(), serde_json::Value::Null);
        let _ = self.client.sender.send(Message::Request(req));
        let _ = self.client.receiver.recv();
        self.send("exit", serde_json::Value::Null);
        if let Some(h) = self.server.take() {
            let _ = h.join();
        }
    }
}
