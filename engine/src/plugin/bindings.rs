//! Host-side bindings of the four worlds, generated from `sdk/wit` by wasmtime's `bindgen!`.
//! The `types` and `host` interfaces are generated once (in `task`) and shared.

#![allow(missing_docs, clippy::all)]

pub mod task {
    wasmtime::component::bindgen!({
        path: "../sdk/wit",
        world: "task",
        with: {
            "l2d2:plugin/host.learned-model": crate::plugin::models::ModelHandle,
        },
    });
}

pub mod dynamics {
    wasmtime::component::bindgen!({
        path: "../sdk/wit",
        world: "dynamics",
        with: {
            "l2d2:plugin/types": crate::plugin::bindings::task::l2d2::plugin::types,
            "l2d2:plugin/host": crate::plugin::bindings::task::l2d2::plugin::host,
        },
    });
}

pub mod segmenter {
    wasmtime::component::bindgen!({
        path: "../sdk/wit",
        world: "segmenter",
        with: {
            "l2d2:plugin/types": crate::plugin::bindings::task::l2d2::plugin::types,
            "l2d2:plugin/host": crate::plugin::bindings::task::l2d2::plugin::host,
        },
    });
}

pub mod baseline {
    wasmtime::component::bindgen!({
        path: "../sdk/wit",
        world: "baseline",
        with: {
            "l2d2:plugin/types": crate::plugin::bindings::task::l2d2::plugin::types,
            "l2d2:plugin/host": crate::plugin::bindings::task::l2d2::plugin::host,
        },
    });
}

pub use task::l2d2::plugin::host as wit_host;
pub use task::l2d2::plugin::types as wit;
