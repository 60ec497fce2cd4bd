"""Utilities every layer may use: atomic and safe file access (`atomic`), output-folder locks
(`locks`), the cache folder (`cache_root`), argument checks (`checks`), markdown tables
(`markdown`) and the shared confidence intervals (`stats`)."""
