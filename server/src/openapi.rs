//! The OpenAPI document served at `/api/v1/openapi.json`. The routes' `#[utoipa::path]`
//! attributes give each operation its own responses; [`complete`] then adds the statuses that
//! the shared layers answer on every route (parsing, auth, the in-flight cap, the request
//! timeout, 500), bounds path ids to int64, lists the error codes with their statuses, and
//! tightens the request schemas to what the handlers validate. `tests/python/test_openapi_conformance.py`
//! keeps the document honest with generated requests.

use dexfly_store::spec::{Preset, names};
use serde_json::{Value, json};
use utoipa::OpenApi;
use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};

use crate::error::{Code, ErrorBody};

#[derive(Debug, OpenApi)]
#[openapi(
    info(
        title = "DexFlyWheel API",
        description = "Upload seeds, run augment/flywheel jobs, follow them, download datasets. \
                       Every error is a JSON `ErrorBody` `{code, message}`; the `Code` schema \
                       lists the codes and the status each one comes with."
    ),
    modifiers(&BearerAuth),
    components(schemas(
        ErrorBody,
        Code,
        dexfly_store::AugmentOverrides,
        dexfly_store::FlywheelOverrides,
        dexfly_store::BaselineOverrides,
        dexfly_store::EvaluateOverrides,
        dexfly_store::ExportOverrides
    ))
)]
pub struct ApiDoc;

struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)),
        );
    }
}

/// The export formats `GET /datasets/{id}/archive?format=` takes (`mcap` is the plain archive).
pub const ARCHIVE_FORMATS: [&str; 3] = ["mcap", "lerobot", "hdf5"];

fn error_response(description: String) -> Value {
    json!({
        "description": description,
        "content": { "application/json": { "schema": { "$ref": "#/components/schemas/ErrorBody" } } }
    })
}

/// `text` for the status of `codes`, naming each code.
fn codes_text(codes: &[Code], text: &str) -> String {
    let names: Vec<String> = codes.iter().map(|c| format!("`{}`", c.name())).collect();
    format!("{}: {text}", names.join(", "))
}

/// Completes the router's document (see the module doc). With `auth_reads` every operation
/// needs a token, reads included, and says so.
pub fn complete(doc: utoipa::openapi::OpenApi, auth_reads: bool) -> utoipa::openapi::OpenApi {
    let mut v = serde_json::to_value(&doc).expect("an OpenAPI document serialises");
    complete_json(&mut v, auth_reads);
    serde_json::from_value(v).expect("the completed OpenAPI document deserialises")
}

fn complete_json(v: &mut Value, auth_reads: bool) {
    let int64 = json!({ "type": "integer", "format": "int64",
                        "minimum": i64::MIN, "maximum": i64::MAX });
    if let Some(paths) = v.pointer_mut("/paths").and_then(Value::as_object_mut) {
        for (path, item) in paths.iter_mut() {
            let Some(item) = item.as_object_mut() else {
                continue;
            };
            for (method, op) in item.iter_mut() {
                if !["get", "post", "put", "patch", "delete", "head"].contains(&method.as_str()) {
                    continue;
                }
                complete_operation(path, op, &int64, auth_reads);
            }
        }
    }
    tighten_schemas(v, &int64);
}

fn complete_operation(path: &str, op: &mut Value, int64: &Value, auth_reads: bool) {
    let mut has_params = path.contains('{');
    if let Some(params) = op.get_mut("parameters").and_then(Value::as_array_mut) {
        has_params |= !params.is_empty();
        for p in params.iter_mut() {
            if p["in"] == "path" && p["name"] == "id" {
                p["schema"] = int64.clone();
            }
            tighten_query_param(p);
        }
    }
    let json_body = op
        .pointer("/requestBody/content/application~1json")
        .is_some();
    let has_body = op.get("requestBody").is_some();
    let secured = op
        .get("security")
        .and_then(Value::as_array)
        .is_some_and(|s| !s.is_empty());
    if auth_reads && !secured {
        op["security"] = json!([{ "bearer": [] }]);
    }
    binary_bodies(op);
    if let Some(sse) = op.pointer_mut("/responses/200/content/text~1event-stream") {
        // A stream of SSE events, each carrying one JobEvent as JSON in its `data`.
        let event = sse["schema"].take();
        sse["schema"] = json!({
            "type": "object",
            "required": ["data"],
            "properties": {
                "event": { "type": "string", "description": "The event's `kind`." },
                "id": { "type": "string", "description": "The event's `id` (for `Last-Event-ID`)." },
                "data": { "type": "string", "contentMediaType": "application/json",
                          "contentSchema": event },
            }
        });
    }
    let mut add = Vec::new();
    if has_params || has_body {
        add.push((
            Code::BadRequest,
            "a path id, query parameter or body that does not parse (an id outside int64, \
             a malformed form, JSON of the wrong shape)",
        ));
    }
    if secured || auth_reads {
        add.push((
            Code::Unauthorized,
            "no `Authorization: Bearer <token>` naming a live token",
        ));
        add.push((
            Code::TooManyRequests,
            "the token already has `--max-inflight-per-token` requests in flight",
        ));
    }
    if json_body {
        add.push((
            Code::PayloadTooLarge,
            "a body larger than the server's upload cap",
        ));
        add.push((
            Code::UnsupportedMediaType,
            "a body without `Content-Type: application/json`",
        ));
    }
    add.push((
        Code::RequestTimeout,
        "not answered within `--request-timeout-ms`; nothing was stored",
    ));
    add.push((
        Code::Internal,
        "an internal failure; the details are in the server log only",
    ));
    let responses = op
        .as_object_mut()
        .expect("an operation is an object")
        .entry("responses")
        .or_insert_with(|| json!({}));
    if let Some(rs) = responses.as_object_mut() {
        for (status, r) in rs.iter_mut() {
            if r.get("description").is_none() {
                // Never empty: utoipa drops an empty description when it writes the document,
                // and OpenAPI requires one (generators refuse the document without it).
                r["description"] = json!(match status.as_str() {
                    "404" => "`not_found`".to_string(),
                    s if s.starts_with('2') => "OK".to_string(),
                    s => s
                        .parse::<u16>()
                        .ok()
                        .and_then(|n| axum::http::StatusCode::from_u16(n).ok())
                        .and_then(|c| c.canonical_reason())
                        .unwrap_or("Error")
                        .to_string(),
                });
            }
        }
    }
    for (code, text) in add {
        let status = code.status().as_u16().to_string();
        match responses.get_mut(&status) {
            // A route's own answer for this status keeps its description; the body is an
            // `ErrorBody` either way.
            Some(r) => {
                if r.get("content").is_none() {
                    r["content"] = error_response(String::new())["content"].clone();
                }
            }
            None => responses[&status] = error_response(codes_text(&[code], text)),
        }
    }
}

/// Files are bytes, not the arrays of integers utoipa makes of `Vec<u8>`.
fn binary_bodies(op: &mut Value) {
    fn fix(content: Option<&mut Value>) {
        let Some(content) = content.and_then(Value::as_object_mut) else {
            return;
        };
        for (media, body) in content.iter_mut() {
            // Mesh uploads and downloads (`model/obj`, `model/gltf-binary`, …) are files too.
            if ["application/octet-stream", "application/x-tar", "image/png"]
                .contains(&media.as_str())
                || media.starts_with("model/")
            {
                body["schema"] = json!({ "type": "string", "format": "binary" });
            }
        }
    }
    fix(op.pointer_mut("/requestBody/content"));
    if let Some(rs) = op.get_mut("responses").and_then(Value::as_object_mut) {
        for r in rs.values_mut() {
            fix(r.get_mut("content"));
        }
    }
}

/// Query parameters whose handlers accept only a fixed set of values.
fn tighten_query_param(p: &mut Value) {
    if p["in"] != "query" {
        return;
    }
    let values: Vec<String> = match p["name"].as_str() {
        Some("task") => dexfly_core::Task::ALL
            .iter()
            .map(|t| t.as_str().to_string())
            .collect(),
        Some("status") => dexfly_store::JobStatus::ALL
            .iter()
            .map(|s| s.to_string())
            .collect(),
        Some("format") => ARCHIVE_FORMATS.iter().map(|s| s.to_string()).collect(),
        Some("camera") => crate::frames::all_camera_names(),
        _ => return,
    };
    p["schema"] = json!({ "type": "string", "enum": values });
}

/// Sets the schema at `ptr` (`Name/properties/field`) to `value`, or with `merge` adds
/// `value`'s keys to it. A missing schema is left alone: the unit tests check every one exists.
fn patch(schemas: &mut serde_json::Map<String, Value>, ptr: &str, value: Value, merge: bool) {
    let Some((name, rest)) = ptr.split_once('/') else {
        return;
    };
    let Some(target) = schemas
        .get_mut(name)
        .and_then(|s| s.pointer_mut(&format!("/{rest}")))
    else {
        return;
    };
    match (target.as_object_mut(), value) {
        (Some(t), Value::Object(add)) if merge => t.extend(add),
        (_, value) => *target = value,
    }
}

/// The request schemas as strict as the handlers' validation.
fn tighten_schemas(v: &mut Value, int64: &Value) {
    let Some(schemas) = v
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    else {
        return;
    };
    if let Some(form) = schemas.get_mut("UploadForm") {
        form["additionalProperties"] = json!(false);
    }
    if let Some(code) = schemas.get_mut("Code") {
        let table: Vec<String> = Code::ALL
            .iter()
            .map(|c| format!("`{}` {}", c.name(), c.status().as_u16()))
            .collect();
        code["description"] = json!(format!(
            "The error codes, each with the HTTP status it comes with: {}.",
            table.join(", ")
        ));
    }
    let tasks: Vec<&str> = dexfly_core::Task::ALL.iter().map(|t| t.as_str()).collect();
    patch(
        schemas,
        "JobRequest/properties/task",
        json!({ "type": "string", "enum": tasks }),
        false,
    );
    patch(
        schemas,
        "SessionRequest/properties/task",
        json!({ "type": "string", "enum": tasks.clone() }),
        false,
    );
    patch(
        schemas,
        "JobRequest/properties/preset",
        json!({ "type": ["string", "null"], "enum": nullable(names::<Preset>()) }),
        false,
    );
    patch(
        schemas,
        "JobRequest/properties/seed_ids",
        json!({ "type": "array", "items": int64 }),
        false,
    );
    patch(
        schemas,
        "JobRequest/properties/overrides",
        json!({ "anyOf": [
            { "type": "null" },
            { "$ref": "#/components/schemas/AugmentOverrides" },
            { "$ref": "#/components/schemas/FlywheelOverrides" },
            { "$ref": "#/components/schemas/BaselineOverrides" },
            { "$ref": "#/components/schemas/EvaluateOverrides" },
            { "$ref": "#/components/schemas/ExportOverrides" },
        ], "description": "The fields of the kind's overrides: AugmentOverrides (augment), \
                           FlywheelOverrides (flywheel), BaselineOverrides (baseline, required), \
                           EvaluateOverrides (evaluate, required) or ExportOverrides (export, \
                           required)." }),
        false,
    );
    let iterations = json!({ "minimum": 1, "maximum": 10 });
    patch(
        schemas,
        "FlywheelOverrides/properties/iterations",
        iterations.clone(),
        true,
    );
    patch(
        schemas,
        "BaselineOverrides/properties/iterations",
        iterations,
        true,
    );
    patch(
        schemas,
        "EvaluateOverrides/properties/set",
        json!({ "pattern": "^(oep|oep_dev|o:[0-9]*[1-9][0-9]*)$" }),
        true,
    );
    patch(
        schemas,
        "EvaluateOverrides/properties/runs",
        json!({ "minimum": 1, "maximum": 20 }),
        true,
    );
    patch(
        schemas,
        "EvaluateOverrides/properties/iteration",
        json!({ "minimum": 1 }),
        true,
    );
    patch(
        schemas,
        "EvaluateOverrides/properties/run_job",
        int64.clone(),
        true,
    );
    patch(
        schemas,
        "ExportOverrides/properties/dataset_id",
        int64.clone(),
        true,
    );
    patch(
        schemas,
        "AugmentOverrides/properties/scenarios",
        json!({ "minimum": 1 }),
        true,
    );
    // Derived datasets: every integer within int64 (what the parser reads; counts and ranges
    // are checked by the handler, a 422), the split's share a fraction.
    patch(
        schemas,
        "DeriveRequest/properties/parents",
        json!({ "items": int64 }),
        true,
    );
    let int64_range = json!({ "minimum": i64::MIN, "maximum": i64::MAX });
    for field in ["per_scenario", "seed"] {
        patch(
            schemas,
            &format!("DeriveRequest/properties/{field}"),
            int64_range.clone(),
            true,
        );
    }
    for field in ["min_length", "max_length"] {
        patch(
            schemas,
            &format!("Selection/properties/{field}"),
            int64_range.clone(),
            true,
        );
    }
    for field in ["envs", "poses", "iterations"] {
        patch(
            schemas,
            &format!("Selection/properties/{field}"),
            json!({ "items": int64 }),
            true,
        );
    }
}

/// A vocabulary's names and `null` (an optional field), as JSON enum values.
fn nullable(names: Vec<&'static str>) -> Vec<Value> {
    names
        .into_iter()
        .map(|n| json!(n))
        .chain([Value::Null])
        .collect()
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;
    use crate::test_support::state;

    async fn document(auth_reads: bool) -> Value {
        let dir = tempfile::tempdir().unwrap();
        let mut st = state(dir.path()).await;
        let mut settings = (*st.settings).clone();
        settings.auth_reads = auth_reads;
        st.settings = std::sync::Arc::new(settings);
        serde_json::to_value(crate::app::api(&st).1).unwrap()
    }

    fn operations(doc: &Value) -> Vec<(String, String, Value)> {
        let mut ops = Vec::new();
        for (path, item) in doc["paths"].as_object().unwrap() {
            for (method, op) in item.as_object().unwrap() {
                if ["get", "post"].contains(&method.as_str()) {
                    ops.push((method.clone(), path.clone(), op.clone()));
                }
            }
        }
        ops
    }

    #[tokio::test]
    async fn every_operation_lists_the_statuses_of_the_shared_layers() {
        let doc = document(false).await;
        // OpenAPI requires a description on every response (the Python client's generator
        // refuses a document without one).
        for (path, item) in doc["paths"].as_object().unwrap() {
            for (method, op) in item.as_object().unwrap() {
                for (status, r) in op["responses"].as_object().into_iter().flatten() {
                    let d = r["description"].as_str().unwrap_or("");
                    assert!(!d.is_empty(), "{method} {path} {status}: no description");
                }
            }
        }
        let ops = operations(&doc);
        assert!(ops.len() >= 17, "{} operations", ops.len());
        for (method, path, op) in &ops {
            let r = &op["responses"];
            let has = |s: u16| r.get(s.to_string()).is_some();
            assert!(has(408) && has(500), "{method} {path}");
            if path.contains("{id}") {
                assert!(has(400) && has(404), "{method} {path}");
                let id = op["parameters"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|p| p["name"] == "id")
                    .unwrap();
                assert_eq!(id["schema"]["format"], "int64", "{path}");
                assert_eq!(id["schema"]["maximum"], json!(i64::MAX), "{path}");
            }
            let secured = op.get("security").is_some();
            assert_eq!(secured, method == "post", "{method} {path}");
            if secured {
                assert!(has(401) && has(429), "{method} {path}");
            }
            for (status, resp) in r.as_object().unwrap() {
                if status.starts_with('4') && status != "416" || status.starts_with('5') {
                    assert_eq!(
                        resp.pointer("/content/application~1json/schema/$ref"),
                        Some(&json!("#/components/schemas/ErrorBody")),
                        "{method} {path} {status}"
                    );
                }
            }
        }
        // With --auth-reads every operation needs the token and says so.
        let doc = document(true).await;
        for (method, path, op) in operations(&doc) {
            assert!(op.get("security").is_some(), "{method} {path}");
            assert!(op["responses"].get("401").is_some(), "{method} {path}");
        }
    }

    #[tokio::test]
    async fn the_error_body_lists_every_code() {
        let doc = document(false).await;
        let s = &doc["components"]["schemas"];
        assert_eq!(
            s["ErrorBody"]["properties"]["code"]["$ref"],
            "#/components/schemas/Code"
        );
        let listed: Vec<String> = s["Code"]["enum"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap().to_string())
            .collect();
        let all: Vec<String> = Code::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(listed, all);
        let text = s["Code"]["description"].as_str().unwrap();
        assert!(text.contains("`insufficient_storage` 507"), "{text}");
    }

    /// The request schemas carry the handlers' limits, and what they allow the validators
    /// accept (so a schema-valid value is never refused for its shape).
    #[tokio::test]
    async fn request_schemas_are_as_strict_as_the_validation() {
        let doc = document(false).await;
        let s = &doc["components"]["schemas"];
        let req = &s["JobRequest"];
        assert_eq!(req["additionalProperties"], false);
        let tasks = req["properties"]["task"]["enum"].as_array().unwrap();
        assert_eq!(tasks.len(), dexfly_core::Task::ALL.len());
        for t in tasks {
            assert!(t.as_str().unwrap().parse::<dexfly_core::Task>().is_ok());
        }
        assert_eq!(
            req["properties"]["overrides"]["anyOf"]
                .as_array()
                .unwrap()
                .len(),
            6,
            "null and one overrides schema a kind"
        );
        let derive = &s["DeriveRequest"];
        assert_eq!(derive["additionalProperties"], false);
        assert_eq!(
            derive["properties"]["parents"]["items"]["maximum"],
            i64::MAX
        );
        assert_eq!(derive["properties"]["seed"]["minimum"], i64::MIN);
        let select = &s["Selection"];
        assert_eq!(select["additionalProperties"], false);
        assert_eq!(select["properties"]["envs"]["items"]["maximum"], i64::MAX);
        assert_eq!(select["properties"]["max_length"]["maximum"], i64::MAX);
        let export = &s["ExportOverrides"];
        assert_eq!(export["additionalProperties"], false);
        assert_eq!(export["required"], json!(["dataset_id", "format"]));
        assert_eq!(export["properties"]["dataset_id"]["format"], "int64");
        // Vocabulary fields are `$ref`s to the enum schemas dexfly-spec derives (through
        // `oneOf` with null where optional): resolve them to their names.
        let names_of = |prop: &Value| -> Vec<Value> {
            if let Some(e) = prop["enum"].as_array() {
                return e.clone();
            }
            let refs: Vec<&Value> = std::iter::once(prop)
                .chain(prop["oneOf"].as_array().into_iter().flatten())
                .collect();
            let r = refs
                .iter()
                .find_map(|p| p["$ref"].as_str())
                .expect("an enum or a $ref to one");
            let name = r.rsplit('/').next().unwrap();
            s[name]["enum"]
                .as_array()
                .expect("the referenced schema is an enum")
                .clone()
        };
        let fly = &s["FlywheelOverrides"]["properties"];
        assert_eq!(fly["iterations"]["minimum"], 1);
        assert_eq!(fly["iterations"]["maximum"], 10);
        assert_eq!(names_of(&fly["ablation"]).len(), 3);
        for a in &names_of(&fly["ablation"]) {
            assert!(dexfly_store::FlywheelOverrides::parse(&json!({ "ablation": a })).is_ok());
        }
        for a in &names_of(&fly["aep_objects"]) {
            assert!(dexfly_store::FlywheelOverrides::parse(&json!({ "aep_objects": a })).is_ok());
        }
        let kinds = names_of(&s["BaselineOverrides"]["properties"]["kind"]);
        assert_eq!(kinds.len(), 7);
        for k in &kinds {
            assert!(dexfly_store::BaselineOverrides::parse(&json!({ "kind": k })).is_ok());
        }
        let eval = &s["EvaluateOverrides"]["properties"];
        assert_eq!(eval["runs"]["maximum"], 20);
        assert!(eval["set"]["pattern"].is_string());
        for set in ["oep", "oep_dev", "o:1", "o:12"] {
            let o = json!({ "run_job": 1, "set": set });
            assert!(dexfly_store::EvaluateOverrides::parse(&o).is_ok(), "{set}");
        }
        let aug = &s["AugmentOverrides"]["properties"];
        assert_eq!(aug["scenarios"]["minimum"], 1);
        for sel in &names_of(&aug["select"]) {
            assert!(dexfly_store::AugmentOverrides::parse(&json!({ "select": sel })).is_ok());
        }
        // The query parameters with a fixed set of values.
        for f in &ARCHIVE_FORMATS[1..] {
            assert!(f.parse::<dexfly_store::spec::ExportFormat>().is_ok(), "{f}");
        }
        let list_jobs = &doc["paths"]["/api/v1/jobs"]["get"]["parameters"];
        let status = list_jobs
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == "status")
            .unwrap();
        assert_eq!(status["schema"]["enum"].as_array().unwrap().len(), 5);
        let upload = &doc["paths"]["/api/v1/seeds"]["post"];
        assert!(
            upload
                .pointer("/requestBody/content/multipart~1form-data")
                .is_some()
        );
    }
}
