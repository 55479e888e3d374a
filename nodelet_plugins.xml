<library path="lib/libmulticam_localization_nodelets">
</library>
