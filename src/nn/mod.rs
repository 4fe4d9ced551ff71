//! Classical networks on candle: MLPs, seeded initialisation, optimizers and clipping.
