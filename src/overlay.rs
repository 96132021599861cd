//! Drawing a result over its image, like the paper's Fig. 5f.
