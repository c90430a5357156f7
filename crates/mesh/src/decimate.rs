//! (module reserved; being written)
