# Local run on a small machine (what `make reproduce` does).
cores: 2
printshellcmds: true
rerun-incomplete: true
keep-going: false
