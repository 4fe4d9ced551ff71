//! QGAIL and classical GAIL (Algorithm 1).
