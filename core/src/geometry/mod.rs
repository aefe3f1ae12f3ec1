//! Shape generators and shape measures.
