//! Speech animation: phone models (distributions of c, Δc, Δ²c per phone in context) and the
//! trajectory generator that turns an `Alignment` into a smooth c(t), with its baselines.
