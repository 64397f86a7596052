# AssemblyBench: `snakemake --cores 2` builds every table and figure of the paper.
include: "workflow/Snakefile"


rule default:
    default_target: True
    input:
        rules.all.input,
