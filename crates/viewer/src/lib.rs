//! The egui desktop viewer, drawing through `ivg-render`. Not built yet: this
//! crate has no API until the viewer issue lands.
